# dcgait.cpg.CPG: super-elliptical oscillators, eqs. 1–3 in coordinates normalized by the axes.
# omega: phase speed; the uncoupled period is 2·A_n/(n·omega) = 0.5 s (2 Hz) at n = 4.
omega: 3.708
# gamma: forcing towards the limit cycle H = 1.
gamma: 4.0
# lam: coupling strength λ; 4 locks the tripod from random phases within 1 s.
lam: 4.0
# saturation: s of the coupling drive λ·s·tanh(Σ_j K_ij v_j / s); bounds the stepping rate.
saturation: 2.0
# n: shape exponent, an integer >= 2 (2: ellipse, 4: rounded rectangle).
n: 4
# cx: horizontal centre c_x of every oscillator (nominal coxa posture, CPG units).
cx: 0.0
# cy: vertical centre c_y; only y above it lifts the foot.
cy: 0.0

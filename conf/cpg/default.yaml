# dcgait.cpg.CPG: super-elliptical oscillators, eqs. 1–3 (per-candidate a, b, K are the 48 params).
# omega: phase speed; the period on the limit cycle is 2ab·A_n/(n·omega) seconds.
omega: 6.0
# gamma: forcing towards the limit cycle H = 1 (large values are stiff at the 120 Hz control rate).
gamma: 3.0
# lam: inter-oscillator coupling strength λ multiplying Σ_j K_ij (y_j − c_y).
lam: 0.2
# n: shape exponent, an integer >= 2 (2: ellipse, 4: rounded rectangle).
n: 4
# cx: horizontal centre c_x of every oscillator (nominal coxa posture, CPG units).
cx: 0.0
# cy: vertical centre c_y; only y above it lifts the foot.
cy: 0.0
# min_axis: lower clamp of a and b (H is undefined at 0; the paper's ranges include 0).
min_axis: 0.5

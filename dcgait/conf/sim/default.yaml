# Rollout settings (dcgait.sim.SimConfig).
duration: 3.5          # seconds of gait after settling
startup: 1.0           # first seconds of the gait, not scored (the coupling's transient)
settle: 0.25           # seconds holding the first CPG targets before the gait starts
control_hz: 120        # motor-command rate (the CPG targets are sampled at this rate)
cpg_substeps: 2        # RK4 steps of the CPG per control period (240 Hz)
physics_hz: 240        # PyBullet step rate (a multiple of control_hz)
solver_iterations: 20  # PyBullet constraint-solver iterations per step
position_gain: 0.5     # position-control gain of every joint

# Rollout settings (dcgait.sim.SimConfig).
duration: 3.0          # seconds of gait after settling
settle: 0.25           # seconds holding the first CPG targets before the gait starts
control_hz: 120        # CPG integration and motor-command rate
physics_hz: 240        # PyBullet step rate (a multiple of control_hz)
solver_iterations: 20  # PyBullet constraint-solver iterations per step
position_gain: 0.5     # position-control gain of every joint

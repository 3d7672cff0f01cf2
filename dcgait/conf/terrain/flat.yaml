# Flat ground plus rows of box obstacles across +Y (dcgait.sim.Terrain); height 0 is flat.
obstacle_height: 0.0   # metres, in [0, 0.1]
first_row: 0.2         # +Y of the first row's near edge (the robot starts at 0)
spacing: 0.25          # between rows' near edges
depth: 0.05            # extent of a row along +Y
width: 2.0             # extent of a row along X
rows: 8
friction: 1.0          # top of the seeded friction band
friction_band: 0.2     # seeded friction is uniform in [friction - band, friction]
jitter: 0.02           # seeded shift of each row along +Y, uniform in [-jitter, jitter] m

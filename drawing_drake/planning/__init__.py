"""Planning: strokes to Cartesian plans to UR5e joint trajectories."""

"""Robot models: loading (DH, MJCF, URDF) onto MuJoCo, configurations, frame kinematics."""

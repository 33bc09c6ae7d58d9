"""Physics: plants and simulated joint failures (MuJoCo)."""

"""QP solver backends behind one registry."""

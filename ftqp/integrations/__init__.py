"""ftqp inside other libraries: mink tasks, the Pinocchio reference."""

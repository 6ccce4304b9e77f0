"""A test kit for launch-free integration tests: a pytest plugin and the simulated arm."""

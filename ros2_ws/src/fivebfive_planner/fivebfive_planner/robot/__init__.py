"""Robot models from a URDF and MoveIt's joint_limits.yaml (standard library, numpy and PyYAML)."""

"""The vessel model once, without ROS (see docs/model.md)."""

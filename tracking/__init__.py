"""Devices and sensing: Flock of Birds protocol, Faro arm, simulated lab, camera and landmarks."""

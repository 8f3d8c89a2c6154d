"""Offscreen rendering (moderngl on EGL): the simulated lab's video, and AR overlays."""

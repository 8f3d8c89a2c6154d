"""The camera: its intrinsic model and where its frames come from."""
from arreg.tracking.camera.model import CameraModel, load_camera, save_camera

__all__ = ["CameraModel", "load_camera", "save_camera"]

"""A stand-in for a camera: what the live source calls on ``cv2.VideoCapture``."""


class FakeCapture:
    """cv2.VideoCapture look-alike (the calls LiveSource makes, with their return types):
    serves a few BGR frames, then end of stream, like a camera unplugged."""

    def __init__(self, frames, opened=True):
        self.frames, self.opened, self.released = list(frames), opened, False
        self.props: dict[int, float] = {}
        self.index = None

    def __call__(self, index):  # stands in for the class: cv2.VideoCapture(index)
        assert isinstance(index, int)
        self.index = index
        return self

    def isOpened(self) -> bool:
        return self.opened and not self.released

    def set(self, prop: int, value: float) -> bool:
        self.props[prop] = float(value)
        return True

    def get(self, prop: int) -> float:
        return self.props.get(prop, 0.0)

    def read(self):
        if not self.isOpened() or not self.frames:
            return False, None
        return True, self.frames.pop(0)

    def release(self) -> None:
        self.released = True

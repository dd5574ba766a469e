"""The error a render reports to the user (and that makes a batch render fail)."""


class SceneError(Exception):
    """Something in the scene the engine cannot render; the message is shown as is."""

"""The one error of unusable input messages, with the kind that names the problem."""
from __future__ import annotations


class BadInputError(ValueError):
    """A message that cannot be used; ``kind`` names the problem (the node's diagnostics counter).

    Kinds raised in the core (:mod:`.bag_messages`, :mod:`.camera_info`): ``bad_encoding``,
    ``bad_size``, ``bad_image``, ``bad_compressed``, ``damaged_compressed``, ``bad_camera_info``,
    ``bad_imu``; the node adds its own (``no_camera_info``, ``stale_imu`` …). The message is one
    line (log parsers read lines): newlines in it become spaces.
    """

    def __init__(self, message: str, kind: str = "bad_image") -> None:
        super().__init__(" ".join(str(message).split()) if "\n" in str(message) else str(message))
        self.kind = kind

    def fresh(self) -> BadInputError:
        """A new error with the same message and kind, to raise for a stored one (a cached refusal).

        Raising the stored instance again would chain each raise's frames onto its traceback, which then
        grows with every frame that meets the same bad input.
        """
        return BadInputError(str(self), self.kind)

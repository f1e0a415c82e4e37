"""Configuration of the SynthRooms generator."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SynthConfig:
    """Everything that shapes a SynthRooms scene (the seed picks one scene).

    Convention: lengths in metres, angles in degrees (converted to radians in the
    records), image sizes in pixels ``(width, height)``.
    """

    # Output size (width, height); None keeps the sampled sensor's native size. K is
    # rescaled with geometry.scale_intrinsics when a size is given.
    size: tuple[int, int] | None = None
    # Camera height above the floor, metres (SUN RGB-D: handheld / tripod capture).
    camera_height: tuple[float, float] = (0.8, 1.8)
    # Pitch: mean and spread (degrees, > 0 looking down), clipped to the range.
    pitch_mean_deg: float = 12.0
    pitch_std_deg: float = 9.0
    pitch_range_deg: tuple[float, float] = (-5.0, 35.0)
    # Roll: spread (degrees), clipped to ±roll_max_deg.
    roll_std_deg: float = 2.0
    roll_max_deg: float = 6.0
    # Objects per scene (all categories, supported ones included), before dropping
    # objects that end up fully outside the view.
    num_objects: tuple[int, int] = (3, 15)
    # Annotated objects below this visibility are kept with ignore=True.
    min_visibility: float = 0.1
    # Objects with fewer visible pixels than this are kept with ignore=True.
    min_visible_pixels: int = 1
    # Sensor noise (std of additive Gaussian noise, in 8-bit levels).
    noise_std: tuple[float, float] = (1.0, 4.0)
    # Probability of a small Gaussian blur (defocus / motion), and its sigma range (px at 640 wide).
    blur_prob: float = 0.6
    blur_sigma: tuple[float, float] = (0.4, 1.0)
    # Auto-exposure: the mean linear luminance the exposure brings the image to (0.3 dim … 0.5 bright),
    # with the gain clipped to exposure_gain so dim rooms stay somewhat dim.
    exposure_key: tuple[float, float] = (0.3, 0.5)
    exposure_gain: tuple[float, float] = (0.3, 3.0)
    # Auto white balance: share of the lights' mean colour the camera corrects (1: a neutral image),
    # and the spread of its per-channel error.
    white_balance: tuple[float, float] = (0.55, 0.95)
    white_balance_error: float = 0.03
    # Probability of JPEG compression as the last step, and its quality range.
    jpeg_prob: float = 0.9
    jpeg_quality: tuple[int, int] = (55, 95)
    # Probability that a scene mixes furniture of any room type (else one room theme).
    mixed_room_prob: float = 0.2

    def __post_init__(self) -> None:
        if self.size is not None:
            w, h = self.size
            if int(w) < 16 or int(h) < 16:
                raise ValueError(f"SynthConfig.size must be at least 16x16 pixels; got {self.size!r}")
        lo, hi = self.num_objects
        if not 1 <= lo <= hi:
            raise ValueError(f"SynthConfig.num_objects must be (lo, hi) with 1 <= lo <= hi; got {self.num_objects!r}")
        if not 0.0 <= self.min_visibility <= 1.0:
            raise ValueError(f"SynthConfig.min_visibility must be in [0, 1]; got {self.min_visibility!r}")
        if self.camera_height[0] > self.camera_height[1] or self.camera_height[0] <= 0.1:
            raise ValueError(f"SynthConfig.camera_height must be (lo, hi) with 0.1 < lo <= hi; "
                             f"got {self.camera_height!r}")

"""PerspectiveNet core: geometry, data, model, training and evaluation, with no ROS imports."""
import os

__version__ = "0.1.0"

#: The most pixels OpenCV decodes in one image (OpenCV's own default is 2**30, 3 GB as BGR): 8192²,
#: ``max_image_side``'s default squared, so even a compressed frame whose header the size check
#: (perspectivenet_core.data.compressed) misread could not make OpenCV allocate more than ~200 MB.
#: OpenCV reads ``OPENCV_IO_MAX_IMAGE_PIXELS`` once, when cv2 is imported (measured: setting it later
#: has no effect), so this applies only where this package is imported before cv2, as in the
#: detector executables; a value already in the environment is kept (raise it for max_image_side > 8192).
OPENCV_MAX_IMAGE_PIXELS = 8192 * 8192
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(OPENCV_MAX_IMAGE_PIXELS))


def configure_cli_logging() -> None:
    """Show the core's INFO messages on stderr, as plain lines; for the command-line programs' ``main``.

    The library only logs (``logging.getLogger(__name__)`` per module) and configures nothing: a
    program embedding it routes or silences ``perspectivenet_core``'s records itself. A program that
    has configured logging already keeps its handlers (``logging.basicConfig`` adds none then).
    """
    import logging

    logging.basicConfig(format="%(message)s")
    logging.getLogger(__name__).setLevel(logging.INFO)

"""PerspectiveNet core: geometry, data, model, training and evaluation, with no ROS imports."""

__version__ = "0.1.0"


def configure_cli_logging() -> None:
    """Show the core's INFO messages on stderr, as plain lines; for the command-line programs' ``main``.

    The library only logs (``logging.getLogger(__name__)`` per module) and configures nothing: a
    program embedding it routes or silences ``perspectivenet_core``'s records itself. A program that
    has configured logging already keeps its handlers (``logging.basicConfig`` adds none then).
    """
    import logging

    logging.basicConfig(format="%(message)s")
    logging.getLogger(__name__).setLevel(logging.INFO)

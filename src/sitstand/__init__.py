"""sitstand: sit-to-stand prediction by optimal control on a multibody model."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sitstand")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

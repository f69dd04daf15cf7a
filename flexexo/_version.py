"""The package's version, in the lowest layer so that any module can name it."""
__version__ = "0.1.0"

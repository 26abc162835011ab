"""panc: reproduce and extend the PANC paper's trajectory tracking of a wheeled mobile robot."""

__version__ = "0.1.0"

"""gnc-cosim: closed-loop GNC co-simulator of an autonomous electric car."""

__version__ = "0.1.0"

"""epicycle: symbolic-to-compiled planetary gearbox and planet-bearing simulation."""

__version__ = "0.1.0"

"""Regions of attraction: brute-force basin maps (:mod:`.basin`) and Lyapunov estimates (:mod:`.lyapunov`)."""

from .basin import BasinResult, basin, plot_basin

__all__ = ["basin", "BasinResult", "plot_basin"]

"""Constitutive kernels: micro-polar hypoplasticity (thesis chapter 2). No dolfinx here."""

from ._numba_cache import configure_cache

configure_cache()   # before the jitted modules are imported

# isort: split

from .hypoplastic import STATUS_MESSAGES, density_factor
from .laws import HypoplasticLaw, LinearCosseratElastic
from .parameters import PRESETS, QUARTZ_SAND, HypoplasticParameters, IntegratorSettings
from .point_update import PointUpdate, update, update_plane_strain

__all__ = [
    "STATUS_MESSAGES", "HypoplasticLaw", "LinearCosseratElastic", "density_factor", "PRESETS", "QUARTZ_SAND", "HypoplasticParameters",
    "IntegratorSettings", "PointUpdate", "update", "update_plane_strain",
]

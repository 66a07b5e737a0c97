"""A 2D weakly compressible SPH solver for viscoplastic (Bingham, Herschel-Bulkley) free-surface
flows: the model of Laigle, Lachamp & Naaim (2007), Comput. Geosci. 11:297-306.

Build a :class:`~sph.scene.Scene`, pick probes from :mod:`sph.probes`, call :func:`sph.run`.
"""
import os

# libgomp's default wait policy costs ~8 ms per parallel region on these VMs (measured with a
# trivial prange loop: 8 ms default, 12 us passive); must be set before numba loads it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from .solver import RunResult, SimulationError, Solver, run  # noqa: E402

__all__ = ["run", "Solver", "RunResult", "SimulationError"]

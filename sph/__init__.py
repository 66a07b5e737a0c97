"""A 2D weakly compressible SPH solver for viscoplastic (Bingham, Herschel-Bulkley) free-surface
flows: the model of Laigle, Lachamp & Naaim (2007), Comput. Geosci. 11:297-306.

Build a :class:`~sph.scene.Scene`, pick probes from :mod:`sph.probes`, call :func:`sph.run`.
"""
import os

# libgomp's wait between parallel regions (a step launches about a dozen), set before numba
# loads it; a caller's own settings win. The default policy once cost ~8 ms per region on
# these VMs (a trivial prange loop: 8 ms default, 12 us passive). Passive alone, a worker
# sleeps at once and waking it costs 50-75 us per region on an Intel VM (2.1 us spinning;
# slope20_h5 to 0.6 s on 2 threads, whole process: 18.7 s passive, 6.9 s spinning), 18.6 us
# on an AMD one (4.4 spinning; whole process 0.99). So a worker spins a while, then sleeps.
OPENMP_ENV = {"OMP_WAIT_POLICY": "PASSIVE", "GOMP_SPINCOUNT": "100000"}
for _key, _value in OPENMP_ENV.items():
    os.environ.setdefault(_key, _value)

from .solver import RunResult, SimulationError, Solver, run  # noqa: E402

__all__ = ["run", "Solver", "RunResult", "SimulationError"]

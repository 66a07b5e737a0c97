"""Compile-time switches of the step loop: each scene runs a kernel built for what it needs.

``stepper.run_steps`` takes the switches as one integer, forced to a numba literal
(``numba.literally``), so numba compiles (and caches) one variant of the whole step per set of
switches and LLVM drops the branches that are off: an inviscid fluid never computes a velocity
gradient or a viscous force, a Newtonian one never evaluates the apparent viscosity, a scene
without obstacles never tests pairs against them, and the viscous time-step limit is only
computed where it can bind (explicit viscous scheme).

=============  ===========================================================================
bit            the step computes
=============  ===========================================================================
VISCOUS        a viscous force (Morris et al. 1997 Laplacian, or the stress form)
STRESS         the paper's stress form T = 2 mu D and its divergence (needs grad u)
IMPLICIT       the viscous force by backward Euler (``implicit``), no viscous dt limit
VARIABLE_MU    the apparent viscosity from the strain rate (Bingham, Herschel-Bulkley)
OBSTACLES      pair tests and guards against solid obstacles
DIFFUSION      the delta-SPH density diffusion (Molteni & Colagrossi 2009)
WINDOW         the obstacle-window pressure probe, sampled inside the loop
SPLIT          ghosts carry their free-slip image in continuity and the artificial
               viscosity (``ghosts.slip_velocity``), the no-slip one in the viscous term
=============  ===========================================================================
"""
from __future__ import annotations

from typing import Any, Callable

from numba import typeof, types

VISCOUS, STRESS, IMPLICIT, VARIABLE_MU, OBSTACLES, DIFFUSION, WINDOW, SPLIT = (
    1 << k for k in range(8))
NAMES = ("viscous", "stress", "implicit", "variable_mu", "obstacles", "diffusion", "window",
         "split")
# LLVM's fast-math flags of the step's kernels (the pair passes, the implicit solve, the
# step loop and what it inlines): reassociation lets the compiler vectorise a pair loop's
# sums and contraction fuse its multiply-adds, so sums are taken in another order and results
# move at rounding level (slope20_h5, dx = 6 mm, the default run's t = 5 s state, blocks of
# 1,000 steps alternated in one process, ``benchmarks/step_ab.py``: 0.855 of the step time on
# 1 thread, 0.924 on 2). Each particle's sums keep one order whatever the thread count, so
# the explicit scheme's bits still do not depend on it. No flag that assumes finite values:
# the step loop tests for NaN and inf; ``arcp`` gained nothing (1.01).
FASTMATH = {"reassoc", "contract"}
# the unspecialised path: every term that is a no-op when its parameter is zero is computed
# anyway (a viscosity law returning a constant, zero obstacles, zero diffusion); a benchmark
# baseline, and a check that specialising changes no result
GENERAL = VISCOUS | VARIABLE_MU | OBSTACLES | DIFFUSION


def switches(viscous: bool, stress: bool, implicit: bool, variable_mu: bool, obstacles: bool,
             diffusion: bool, window: bool, split: bool = False) -> int:
    """The switch word of a scene; terms that cannot apply are dropped (a stress form or a
    variable viscosity without viscosity, the implicit scheme without the Laplacian form)."""
    bits = 0
    if viscous:
        bits |= VISCOUS
        if stress:
            bits |= STRESS
        elif implicit:
            bits |= IMPLICIT
        if variable_mu:
            bits |= VARIABLE_MU
    if obstacles:
        bits |= OBSTACLES
    if diffusion:
        bits |= DIFFUSION
    if window:
        bits |= WINDOW
    if split:
        bits |= SPLIT
    return bits


def describe(bits: int) -> list[str]:
    """Names of the switches that are on (for run.json)."""
    return [name for k, name in enumerate(NAMES) if bits & (1 << k)]


def compiled_for(dispatcher: Any, args: tuple, bits: int | None = None) -> Callable:
    """The variant of a ``literally``-specialised kernel for ``args`` and switch word ``bits``
    (without ``bits``: of a plain kernel for ``args``), as a direct entry point (compiled or
    loaded from the cache once per process). The entry point does not check its arguments:
    call it only with arguments of the types of ``args``.

    Calling the dispatcher itself with a plain int would, on every call, first try to compile
    a non-literal variant (the whole untyped pipeline, inlining included: seconds) before
    ``literally`` redirects it; asking for the literal signature skips that.
    """
    sig = tuple(typeof(a) for a in args) + (() if bits is None else (types.literal(bits),))
    found = dispatcher.overloads.get(sig)
    if found is None:
        dispatcher.compile(sig)
        found = dispatcher.overloads[sig]
    return found.entry_point

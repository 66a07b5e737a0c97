"""Explicit time-step limits of weakly compressible SPH (Monaghan 1992; Morris et al. 1997).

.. math::
    \\Delta t = \\min\\left(C_{cfl} \\frac{h}{c + |u|_{max}},\\;
    C_f \\sqrt{\\frac{h}{|a|_{max}}},\\; C_\\nu \\frac{\\rho h^2}{\\mu_{max}}\\right)

computed each step by ``stepper.time_step``; an inviscid scene has no viscous limit.
"""
LIMITS = ("acoustic", "force", "viscous")

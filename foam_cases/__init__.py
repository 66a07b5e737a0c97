"""OpenFOAM interFoam side of the harness: the flume case template, its generation from plain
parameters, running it (serial or MPI) and reading the observables back.

Usable on its own (it knows nothing about the ``compare`` package)::

    from foam_cases import FlumeParams, write_case, run, read_rows
    write_case(FlumeParams(dx=0.01, t_end=1.0), "flume")
    run("flume")
    rows = read_rows("flume")
"""
from .generate import read_meta, template_dir, write_case
from .params import FlumeParams, ParamError
from .reader import final_alpha, read_rows
from .runner import FoamError, FoamNotFound, run

__all__ = ["FlumeParams", "ParamError", "write_case", "read_meta", "template_dir", "run",
           "read_rows", "final_alpha", "FoamError", "FoamNotFound"]

"""Nonlinear bicycle dynamics: the Frosali-Ricci model with trail (Carvallo-Whipple).

Modules
-------

Parameters
----------
    Meijaard (2007) and Frosali-Ricci parameter sets; tables of parameters,
    states and inputs.
kinematics
    The paper's rotation matrices, pitch (eq. 7 and exact), front contact.
eom
    Numerical Kane's equations with the rolling constraints imposed.
model
    Public API of the nonlinear model: ``State``, ``derivatives``, ``energy``,
    ``simulate``.
linear
    Canonical matrices M, C1, K0, K2 by linearizing the nonlinear model;
    eigenvalues, weave and capsize speeds.
seed_model
    The paper's zero-caster model (its section 9), derived independently.
integrator
    Dormand-Prince 5(4) with exact step ends, state save/restore and event location.
measured
    Moore's (2012) measured bicycles by name, from the optional ``bicycleparameters``.

The package uses only numpy and the standard library at run time (``measured``:
also the optional ``bicycleparameters``).
"""

from .parameters import BenchmarkParameters, FrosaliRicciParameters

__all__ = ["BenchmarkParameters", "FrosaliRicciParameters"]
__version__ = "0.1.0"

"""The one place where quadratic programs are solved.

Every QP of the package has the form

    minimise ½ xᵀHx + fᵀx   subject to   lb <= x <= ub,   lower <= A x <= upper,

and is solved by a backend chosen by name: ``goldfarb-idnani`` (the default: the compiled
exact dual active-set solver of :mod:`quadcbf.qp.compiled`, which the control step calls
from compiled code), ``daqp`` and ``quadprog`` (native APIs), or ``qpsolvers:NAME`` for any
solver that qpsolvers knows.
"""

from quadcbf.qp.backends import available_backends
from quadcbf.qp.backends import buffer_solver
from quadcbf.qp.backends import get_backend
from quadcbf.qp.backends import solve
from quadcbf.qp.compiled import NAME as COMPILED
from quadcbf.qp.problem import QP
from quadcbf.qp.problem import QPResult
from quadcbf.qp.problem import QPStatus

__all__ = [
    "COMPILED",
    "QP",
    "QPResult",
    "QPStatus",
    "available_backends",
    "buffer_solver",
    "get_backend",
    "solve",
]

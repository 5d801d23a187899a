"""The one place where quadratic programs are solved.

Every QP of the package has the form

    minimise ½ xᵀHx + fᵀx   subject to   lb <= x <= ub,   lower <= A x <= upper,

and is solved by a backend chosen by name: ``daqp`` (default, native API), ``quadprog``
(native API) or ``qpsolvers:NAME`` for any solver that qpsolvers knows.
"""

from quadcbf.qp.backends import available_backends, solve
from quadcbf.qp.problem import QP, QPResult, QPStatus

__all__ = ["QP", "QPResult", "QPStatus", "available_backends", "solve"]

"""Certificates: the Riccati construction behind both layers' control Lyapunov functions
(the CLF and CBF rows themselves are kernels: :mod:`quadcbf.kernels.position`,
:mod:`quadcbf.kernels.attitude`, :mod:`quadcbf.kernels.barriers`)."""

from quadcbf.certificates.riccati import care_double_integrator

__all__ = ["care_double_integrator"]

"""Estimation (issue 9): the vehicle's state estimator and the obstacle trackers."""

from quadcbf.estimation.kalman import predict, update
from quadcbf.estimation.tracker import ObstacleTracker
from quadcbf.estimation.vehicle import VehicleEstimator, propagate

__all__ = ["ObstacleTracker", "VehicleEstimator", "predict", "propagate", "update"]

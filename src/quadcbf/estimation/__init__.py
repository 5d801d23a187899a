"""Estimation (issue 9): the vehicle's state estimator and the obstacle trackers."""

from quadcbf.estimation.kalman import predict
from quadcbf.estimation.kalman import update
from quadcbf.estimation.tracker import ObstacleTracker
from quadcbf.estimation.vehicle import VehicleEstimator
from quadcbf.estimation.vehicle import propagate

__all__ = ["ObstacleTracker", "VehicleEstimator", "predict", "propagate", "update"]

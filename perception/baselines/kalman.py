"""The two constant-velocity Kalman filters of the baselines.

``BoxFilter`` is SORT's (state x, y, area, ratio and the velocities of the first
three, filterpy's update equations), also used by OC-SORT. The ``xyah_*`` functions
are ByteTrack's filter (DeepSORT's state x, y, aspect, height and four velocities,
with noise scaled by the box height). Both keep the reference's order of arithmetic
so that tracker outputs agree with the reference implementations digit for digit.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

_BOX_TRANSITION = np.eye(7)
_BOX_TRANSITION[0, 4] = _BOX_TRANSITION[1, 5] = _BOX_TRANSITION[2, 6] = 1.0
_BOX_OBSERVATION = np.eye(4, 7)


class BoxFilter:
    """Kalman filter over the (7, 1) column x, y, s, r, vx, vy, vs."""

    def __init__(self, measurement: np.ndarray) -> None:
        self.state = np.zeros((7, 1))
        self.state[:4] = measurement
        self.covariance = np.eye(7)
        self.covariance[4:, 4:] *= 1000.0  # the velocities are unobserved at birth
        self.covariance *= 10.0
        self.process_noise = np.eye(7)
        self.process_noise[-1, -1] *= 0.01
        self.process_noise[4:, 4:] *= 0.01
        self.measurement_noise = np.eye(4)
        self.measurement_noise[2:, 2:] *= 10.0

    def predict(self) -> None:
        F = _BOX_TRANSITION
        self.state = np.dot(F, self.state)
        self.covariance = np.dot(np.dot(F, self.covariance), F.T) + self.process_noise

    def update(self, measurement: np.ndarray) -> None:
        """Correct with a (4, 1) measurement, with filterpy's Joseph-form covariance."""
        H = _BOX_OBSERVATION
        R = self.measurement_noise
        residual = measurement - np.dot(H, self.state)
        PHT = np.dot(self.covariance, H.T)
        gain = np.dot(PHT, np.linalg.inv(np.dot(H, PHT) + R))
        self.state = self.state + np.dot(gain, residual)
        I_KH = np.eye(7) - np.dot(gain, H)
        self.covariance = np.dot(np.dot(I_KH, self.covariance), I_KH.T) + np.dot(np.dot(gain, R), gain.T)


_XYAH_TRANSITION = np.eye(8)
_XYAH_TRANSITION[range(4), range(4, 8)] = 1.0
_XYAH_OBSERVATION = np.eye(4, 8)
_POSITION_WEIGHT = 1.0 / 20
_VELOCITY_WEIGHT = 1.0 / 160


def xyah_initiate(measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of a new track from one x, y, aspect, height measurement."""
    h = measurement[3]
    std = [
        2 * _POSITION_WEIGHT * h,
        2 * _POSITION_WEIGHT * h,
        1e-2,
        2 * _POSITION_WEIGHT * h,
        10 * _VELOCITY_WEIGHT * h,
        10 * _VELOCITY_WEIGHT * h,
        1e-5,
        10 * _VELOCITY_WEIGHT * h,
    ]
    return np.r_[measurement, np.zeros_like(measurement)], np.diag(np.square(std))


def xyah_multi_predict(means: np.ndarray, covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 8) means and (N, 8, 8) covariances one frame ahead."""
    h = means[:, 3]
    std_pos = [_POSITION_WEIGHT * h, _POSITION_WEIGHT * h, 1e-2 * np.ones_like(h), _POSITION_WEIGHT * h]
    std_vel = [_VELOCITY_WEIGHT * h, _VELOCITY_WEIGHT * h, 1e-5 * np.ones_like(h), _VELOCITY_WEIGHT * h]
    variances = np.square(np.r_[std_pos, std_vel]).T
    motion_cov = np.asarray([np.diag(v) for v in variances])
    F = _XYAH_TRANSITION
    left = np.dot(F, covariances).transpose((1, 0, 2))
    return np.dot(means, F.T), np.dot(left, F.T) + motion_cov


def xyah_update(mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Correct one track's mean and covariance with an x, y, aspect, height measurement."""
    H = _XYAH_OBSERVATION
    h = mean[3]
    innovation_cov = np.diag(np.square([_POSITION_WEIGHT * h, _POSITION_WEIGHT * h, 1e-1, _POSITION_WEIGHT * h]))
    projected_mean = np.dot(H, mean)
    projected_cov = np.linalg.multi_dot((H, covariance, H.T)) + innovation_cov
    factor = scipy.linalg.cho_factor(projected_cov, lower=True, check_finite=False)
    gain = scipy.linalg.cho_solve(factor, np.dot(covariance, H.T).T, check_finite=False).T
    new_mean = mean + np.dot(measurement - projected_mean, gain.T)
    return new_mean, covariance - np.linalg.multi_dot((gain, projected_cov, gain.T))

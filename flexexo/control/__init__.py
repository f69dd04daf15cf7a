"""The controllers and what they measure.

``base`` (:class:`Controller`, a frozen value with one CasADi law), ``pid``
(the paper's PID), ``supertwisting`` (ISTSMC of Eq. 9 and STSMC of Eq. 8),
``discretization`` (how the sliding-mode laws are sampled), ``differentiators``
(rate estimators) and ``sensors`` (encoders, noise, rate estimation).
"""
from flexexo.control.base import Controller
from flexexo.control.differentiators import FilteredDifference, LevantDifferentiator
from flexexo.control.pid import PID
from flexexo.control.sensors import Sensor
from flexexo.control.supertwisting import ISTSMC, STSMC

__all__ = ["Controller", "PID", "STSMC", "ISTSMC", "Sensor",
           "FilteredDifference", "LevantDifferentiator"]

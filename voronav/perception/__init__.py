"""Detectors and captioners behind small protocols."""


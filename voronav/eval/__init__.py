"""Metrics, episode runner, parallel and Ray backends, reports (paper section 4)."""


"""Semantic map built from depth, masks and pose (paper 3.2)."""


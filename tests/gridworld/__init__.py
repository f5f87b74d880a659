"""Tests of robolearn.gridworld."""

"""Tests of robolearn.spinbot."""

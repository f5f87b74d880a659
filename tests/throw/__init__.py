"""Tests of robolearn.throw."""

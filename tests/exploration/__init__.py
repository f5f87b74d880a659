"""Tests of robolearn.exploration."""

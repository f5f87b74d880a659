"""Tests of robolearn.identification."""

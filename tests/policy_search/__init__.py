"""Tests of robolearn.policy_search."""

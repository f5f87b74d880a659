"""Adversarial tests: every input a user can type is refused cleanly or answered right."""

"""Test helpers (fake environments) that the test suite and users' own tests can share."""

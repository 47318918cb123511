"""Training entry points and RL Zoo-format configs (issue #5). Empty until then."""

"""Recipes built from configs: the paper's Section 5."""

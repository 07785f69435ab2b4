"""Built-in configurations (TOML files), addressed by name: ``fosmc run paper``."""

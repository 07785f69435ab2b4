"""Built-in studies for `fosmc sweep NAME`."""

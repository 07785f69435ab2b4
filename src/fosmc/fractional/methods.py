"""Names and codes of the fractional-operator methods (no imports: read by configs and kernels)."""

METHODS: dict[str, int] = {"soe": 0, "gl": 1, "gl-direct": 2, "pi-direct": 3, "oustaloup": 4, "gl-window": 5}
SOE, GL, GL_DIRECT, PI_DIRECT, OUSTALOUP, GL_WINDOW = (METHODS[m] for m in ("soe", "gl", "gl-direct", "pi-direct",
                                                                    "oustaloup", "gl-window"))

"""The engines that run the sampled-data loop: ``compiled`` (one compiled function) and
``python`` (compiled steps around a Python plant); [`fosmc.simulate.simulate`][fosmc.simulate.simulate] picks one."""

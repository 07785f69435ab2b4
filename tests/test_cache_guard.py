from fosmc._cache_guard import ensure_fresh_cache, kernel_files


def test_stale_numba_cache_is_dropped_when_a_kernel_file_changes(tmp_path):
    for rel in kernel_files():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("# kernel\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    ensure_fresh_cache(tmp_path)
    (cache / "loop.two_link_loop-30.py311.nbi").write_text("index")
    assert ensure_fresh_cache(tmp_path) is False  # sources unchanged: cache kept
    assert (cache / "loop.two_link_loop-30.py311.nbi").exists()
    (tmp_path / "models" / "two_link.py").write_text("# kernel, edited\n")
    assert ensure_fresh_cache(tmp_path) is True
    assert not (cache / "loop.two_link_loop-30.py311.nbi").exists()


def test_every_builtin_law_module_is_a_kernel_file():
    from pathlib import Path

    import fosmc
    from fosmc.controllers import registry

    root = Path(fosmc.__file__).parent
    files = {root / f for f in kernel_files()}
    for kind in registry.kinds():
        assert Path(__import__("sys").modules[registry.get(kind).__module__].__file__) in files

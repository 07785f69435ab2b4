from fosmc._cache_guard import _KERNEL_FILES, ensure_fresh_cache


def test_stale_numba_cache_is_dropped_when_a_kernel_file_changes(tmp_path):
    for rel in _KERNEL_FILES:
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

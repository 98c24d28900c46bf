"""numba's on-disk cache does not see edits of a helper in another module; refresh() does."""

import subprocess
import sys
import textwrap

from sizeeffect.numba_cache import STAMP, refresh, sources_digest


def _make_package(root, name, with_refresh):
    pkg = root / name
    pkg.mkdir()
    init = "from sizeeffect.numba_cache import refresh\nrefresh(__file__)\n" if with_refresh else ""
    (pkg / "__init__.py").write_text(init)
    (pkg / "helper.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef f():\n"
                                   "    return 1\n")
    (pkg / "kernel.py").write_text(textwrap.dedent("""\
        from numba import njit
        from .helper import f

        @njit(cache=True)
        def g():
            return 10 * f()
        """))
    return pkg


def _call(root, name):
    code = f"from {name}.kernel import g; print(g())"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                         check=True)
    return int(out.stdout)


def test_an_edited_helper_reaches_a_cached_caller_only_with_refresh(tmp_path):
    for name, with_refresh, after_edit in (("stale", False, 10), ("fresh", True, 20)):
        pkg = _make_package(tmp_path, name, with_refresh)
        assert _call(tmp_path, name) == 10  # compiles and writes the cache
        (pkg / "helper.py").write_text((pkg / "helper.py").read_text().replace("return 1",
                                                                               "return 2"))
        assert _call(tmp_path, name) == after_edit  # numba alone keeps the old helper


def test_refresh_drops_cached_code_only_when_a_source_changed(tmp_path):
    init = tmp_path / "__init__.py"
    init.write_text("")
    (tmp_path / "a.py").write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "a.f-3.py311.nbi").write_bytes(b"index")
    (cache / "a.f-3.py311.1.nbc").write_bytes(b"code")
    (cache / "a.cpython-311.pyc").write_bytes(b"bytecode")
    assert refresh(init)  # no stamp yet: whatever is cached is of unknown origin
    assert sorted(p.name for p in cache.iterdir()) == sorted([STAMP, "a.cpython-311.pyc"])
    assert (cache / STAMP).read_text() == sources_digest(tmp_path)
    (cache / "a.f-3.py311.nbi").write_bytes(b"index")
    assert not refresh(init) and (cache / "a.f-3.py311.nbi").exists()
    (tmp_path / "a.py").write_text("x = 2\n")
    assert refresh(init) and not (cache / "a.f-3.py311.nbi").exists()

"""numpy's huge-page advice off in delaymap's own processes, the user's choice kept."""

from __future__ import annotations

from numpy._core import multiarray

from delaymap.host_memory import no_hugepage_advice


def test_the_advice_goes_off_unless_the_user_chose(monkeypatch):
    before = multiarray._set_madvise_hugepage(True)
    try:
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
        assert no_hugepage_advice() is False
        assert multiarray._set_madvise_hugepage(True) is True  # left on: the user's choice
        monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE")
        assert no_hugepage_advice() is True
        assert multiarray._set_madvise_hugepage(True) is False  # it was off
    finally:
        multiarray._set_madvise_hugepage(before)

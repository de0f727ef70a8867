"""BLAS threads are set by the library per stage (nonaffine.util.threads), with overrides."""

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from nonaffine.errors import InputError
from nonaffine.util import threads


def blas_threads_now() -> set[int]:
    return {d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"}


@pytest.fixture(autouse=True)
def no_override(monkeypatch):
    monkeypatch.delenv(threads.ENV, raising=False)
    threads.set_blas_threads(None)
    yield
    threads.set_blas_threads(None)


def test_sparse_stage_runs_on_one_thread_and_restores():
    before = blas_threads_now()
    with threads.blas_threads("sparse"):
        assert blas_threads_now() == {1}
    assert blas_threads_now() == before


def test_dense_stage_default_and_every_core_when_asked(monkeypatch):
    with threads.blas_threads("dense"):
        assert blas_threads_now() == {threads.STAGE_THREADS["dense"]}
    monkeypatch.setitem(threads.STAGE_THREADS, "dense", None)  # None: every usable core
    with threads.blas_threads("dense"):
        assert blas_threads_now() == {threads.usable_cores()}


def test_environment_and_function_override(monkeypatch):
    monkeypatch.setenv(threads.ENV, "1")
    with threads.blas_threads("dense"):
        assert blas_threads_now() == {1}
    threads.set_blas_threads(2)  # the function wins over the environment
    assert threads.threads_for("sparse") == 2


@pytest.mark.parametrize("bad", ["0", "-1", "two", "1.5", " "])
def test_bad_override_is_an_input_error(monkeypatch, bad):
    if bad.strip():
        monkeypatch.setenv(threads.ENV, bad)
        with pytest.raises(InputError, match=threads.ENV):
            threads.threads_for("sparse")
    with pytest.raises(InputError):
        threads.set_blas_threads(bad)


def test_unknown_stage_is_refused():
    with pytest.raises(ValueError, match="unknown stage"):
        threads.threads_for("gpu")


def test_decorated_function_sees_its_limit():
    seen = []

    @threads.in_stage("sparse")
    def work():
        seen.append(blas_threads_now())
        return np.ones(3).sum()

    assert work() == 3.0
    assert seen == [{1}]

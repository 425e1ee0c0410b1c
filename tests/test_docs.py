"""The runnable examples in docstrings (Python modules and the native module) pass."""

import doctest
import io

import pytest

import hooke
import hooke._native
import hooke._progress
import hooke.live
import hooke.recording
import hooke.scene_file
import hooke.scenes
import hooke.simulation


@pytest.mark.parametrize("module", [hooke, hooke._native, hooke.simulation, hooke.scenes, hooke._progress, hooke.recording, hooke.scene_file, hooke.live])
def test_docstring_examples(module):
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(module, module.__name__)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.attempted > 0, f"{module.__name__} has no examples"
    assert res.failed == 0


def test_every_public_native_class_has_an_example_or_doc():
    for name in hooke._native.__all__:
        obj = getattr(hooke._native, name)
        if isinstance(obj, type):
            assert obj.__doc__, f"{name} has no docstring"


class FakeTty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_draws_on_a_terminal_only():
    tty = FakeTty()
    p = hooke._progress.Progress(2.0, "run", stream=tty)
    p.update(1.0)
    p.update(2.0)
    p.close()
    text = tty.getvalue()
    assert "run [" in text and " 50.0%" in text and "100.0%" in text and text.endswith("\n")
    plain = io.StringIO()
    q = hooke._progress.Progress(2.0, "run", stream=plain)
    q.update(1.0)
    q.close()
    assert plain.getvalue() == ""

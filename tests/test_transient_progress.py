"""The terminal progress bar: silent off a terminal, a single redrawn line on one."""
import io

from rheoflow.progress import ProgressBar


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_silent_when_not_a_terminal():
    stream = io.StringIO()
    with ProgressBar(10.0, stream=stream) as bar:
        bar.update(5.0, force=True)
    assert stream.getvalue() == ""


def test_redraws_one_line_on_a_terminal():
    stream = Terminal()
    with ProgressBar(10.0, label="t", stream=stream) as bar:
        bar.update(2.5, note="dt 1e-3 s", force=True)
        bar.update(10.0, force=True)
    text = stream.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert " 25.0%" in text and "dt 1e-3 s" in text and "100.0%" in text


def test_clamps_beyond_the_total():
    assert "100.0%" in ProgressBar(1.0, enabled=False).line(3.0)

"""nermo_topics.log_once: each key is logged once, at its level, with the node's suffix."""
from nermo_topics.log_once import LogOnce


class Recorder:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(("warning", text))

    def error(self, text):
        self.lines.append(("error", text))


def test_each_key_is_logged_once_at_its_level_with_the_suffix():
    rec = Recorder()
    once = LogOnce(rec, " (counted)")
    assert once("nan", "a NaN action") and not once("nan", "a NaN action again")
    assert once("port", "lost the port", "error")
    assert not once("nan", "a third time", "error")
    assert rec.lines == [("warning", "a NaN action (counted)"), ("error", "lost the port (counted)")]

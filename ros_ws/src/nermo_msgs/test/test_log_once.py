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


def test_keys_of_different_levels_on_a_real_rclpy_logger():
    """rclpy ties a severity to the source line that logs: one line logging info, then warning,
    raised ValueError inside a node's callback (decoder_node died of it)."""
    import pytest
    import rclpy.logging
    once = LogOnce(rclpy.logging.get_logger("log_once_test"))
    assert once("a", "at info", "info") and once("b", "at warning") and once("c", "at error", "error")
    assert once("d", "at info again", "info") and once("e", "at warning again", "warning")
    with pytest.raises(ValueError, match="info, warning or error"):
        once("f", "a level that does not exist", "loud")

"""Log each kind of problem once per node.

The stack's rule for bad input at a running node: count it (on /diagnostics), log it once, go
on. Every node keeps one LogOnce and calls it with a key per kind of problem; the first call
of a key logs, later ones are silent (the count keeps going up on /diagnostics)."""
from __future__ import annotations


class LogOnce:
    def __init__(self, logger, suffix: str = ""):
        self._logger = logger
        self._suffix = suffix          # appended to every message, e.g. where the counts are
        self._seen: set[str] = set()

    def __call__(self, key: str, text: str, level: str = "warning") -> bool:
        """Log `text` at `level` (an rclpy logger method: info, warning, error) if `key` was not
        logged before; True if it was logged now."""
        if key in self._seen:
            return False
        self._seen.add(key)
        text += self._suffix
        # one call site per level: rclpy refuses a second severity from the same source line
        # ("Logger severity cannot be changed between calls"), which killed decoder_node once
        if level == "info":
            self._logger.info(text)
        elif level == "warning":
            self._logger.warning(text)
        elif level == "error":
            self._logger.error(text)
        else:
            raise ValueError(f"LogOnce level must be info, warning or error, got {level!r}")
        return True

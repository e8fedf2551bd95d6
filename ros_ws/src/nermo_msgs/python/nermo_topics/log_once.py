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
        getattr(self._logger, level)(text + self._suffix)
        return True

"""A plugin module whose import fails (the tests expect a clean ConfigError, not a traceback)."""

raise RuntimeError("this plugin is broken on purpose")

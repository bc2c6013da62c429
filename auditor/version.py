"""The auditor's version, in a module of its own: the layers that write it into reports import
it without importing the package's `check` (and so the whole audit) with it."""

__version__ = "0.1.0"

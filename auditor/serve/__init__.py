"""The lab's audit service (``auditor serve``), being built.

What exists: :mod:`auditor.serve.store`, the job and result store (SQLite in
WAL mode, uploaded logs named by content hash, deduplication by log and
configuration hash, recovery of jobs a stopped service left running, one
retry for a job whose worker died). Not yet: the HTTP API, the workers that
run the queue, the web page and the ``auditor serve`` command; until they
exist nothing in the command line uses this package.
"""

"""The lab's audit service (``auditor serve``), being built.

What exists:

- :mod:`auditor.serve.store`: jobs in SQLite (WAL mode), uploaded logs
  named by content hash, deduplication by log and configuration hash,
  recovery of jobs a stopped service left running, one retry for a job
  whose worker died;
- :mod:`auditor.serve.worker`: one audit as a worker process runs it, with
  its reports written into the job's result folder;
- :mod:`auditor.serve.runner`: the thread that feeds the queue to the
  worker processes;
- :mod:`auditor.serve.app`: the HTTP API (FastAPI).

Not yet: API keys (so the service listens on this machine only), registered
platforms and cueing files, per-job memory and time limits, the Dask
scheduler, the web page and the recording viewer. ``auditor submit`` is the
client (:mod:`auditor.commands.submit`).
"""

"""The lab's audit service (``auditor serve``): upload a log, get a verdict, reports and a recording.

- :mod:`auditor.serve.store`: jobs in SQLite (WAL mode); uploaded logs and
  TOMLs named by content hash; deduplication by log and configuration hash;
  recovery of jobs a stopped service left running;
- :mod:`auditor.serve.job`: a job as typed data (:class:`~auditor.serve.job.JobConfig`,
  :class:`~auditor.serve.job.JobStatus`, the :class:`~auditor.serve.job.Task` a worker runs);
- :mod:`auditor.serve.upload`: the multipart form, parsed as it streams in;
- :mod:`auditor.serve.pool`: the service's worker processes, with per-job
  memory and time limits, or a Dask cluster;
- :mod:`auditor.serve.runner`: the thread that feeds the queue to the pool;
- :mod:`auditor.serve.worker`: one audit as a worker runs it (the verdict,
  and on demand the HTML report and the recording);
- :mod:`auditor.serve.warmup`: the small audit the workers' fork server runs once;
- :mod:`auditor.serve.config`: the lab's TOML (platforms, cueings, API keys, limits);
- :mod:`auditor.serve.app`: the HTTP API (FastAPI);
- :mod:`auditor.serve.web` and its templates: the page (Jinja2);
- :mod:`auditor.serve.viewer`: Rerun's web viewer, served by the service.

``auditor submit`` is the client (:mod:`auditor.commands.submit`). The
user's reference is docs/serve.md.
"""

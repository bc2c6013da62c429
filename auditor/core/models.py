"""The names of the platform's dynamics models: what ``--model``, a job's ``model`` and the model take.

:data:`MODELS` lives here, below every layer, so that a command's ``--help``
(which loads no numpy and no model) and the service's API offer exactly the
names :func:`auditor.platform.dynamics.inverse_dynamics` accepts: the model
itself re-exports it as ``auditor.platform.dynamics.MODELS``. ``"paper"`` is
Eqs 11-12 as the paper writes them (the default); ``"exact"`` keeps the
terms it drops (docs/model.md).
"""

#: The dynamics models, the default first.
MODELS = ("paper", "exact")

"""Replaying an audited demand on a motion platform in real time, and an emulator to rehearse it.

- :mod:`auditor.replay.protocols`: the packet layouts (one module each);
- :mod:`auditor.replay.link`: where packets go (UDP, or a file);
- :mod:`auditor.replay.plan`: the frames to send: the audited demand at the
  replay rate, with ramps from and to the neutral pose planned within the
  platform's limits and checked by the model;
- :mod:`auditor.replay.clock`: sending at absolute deadlines, with lateness
  statistics and a stop that ramps to neutral;
- :mod:`auditor.replay.session`: one session on a link (the handshake, the
  feedback watchdog, the signals, the stop and the park), returning a
  frozen :class:`~auditor.replay.session.ReplayOutcome`;
- :mod:`auditor.replay.record`: the Rerun recording of what was sent and fed back;
- :mod:`auditor.replay.emulator`: a UDP server that follows the packets like
  a platform and checks every set-point with the model.
"""

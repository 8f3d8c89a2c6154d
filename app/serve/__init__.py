"""``arreg serve``: a tracker's readings corrected one by one as they arrive, served live.

* :mod:`.service` the loop: read a batch, correct each reading, send it over OpenIGTLink
  (``NAME`` corrected, ``NAMERaw`` as read) and to the Flock of Birds proxy;
* :mod:`.source` opening the tracker (a ``sim://`` source paced to real time);
* :mod:`.names` the OpenIGTLink device names (20 bytes at most);
* :mod:`.stamps` the header timestamp of a reading (seconds since 1970 UTC);
* :mod:`.latency` the added latency record (p50/p99 over the last seconds);
* :mod:`.status` the once-a-second status line;
* :mod:`.checks` the model's receiver serial against the source's.
"""

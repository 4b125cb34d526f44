"""Imported once by the campaign process pool's forkserver (``set_forkserver_preload`` in
:class:`~marine_ftc.campaign.executors.PoolExecutor`): it loads the simulator and its compiled
kernels, so every worker forked from that server starts with them in memory instead of loading
them again (about 1.5 s per worker).  Importing it runs a tiny simulation: nothing else
imports it."""

from marine_ftc.campaign.worker import warm_up_kernels

warm_up_kernels()

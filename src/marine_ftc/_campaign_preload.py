"""Imported once by the campaign process pool's forkserver (``set_forkserver_preload``): it
loads the simulator and its compiled kernels, so every worker forked from that server starts
with them in memory instead of loading them again (about 1.5 s per worker)."""

from marine_ftc.campaign import warm_up_kernels

warm_up_kernels()

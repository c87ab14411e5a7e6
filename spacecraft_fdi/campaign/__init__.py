# SPDX-License-Identifier: Apache-2.0
"""Monte Carlo campaigns: many simulated runs, replayed under several FDI configurations.

``spec`` (campaign file format, validation, the run list), ``run`` (one run: simulate in
memory, replay, judge), ``engine`` (dask.distributed execution, streaming records, resume),
``stats`` (summary statistics with 95 % bounds), ``figures`` (the plots). ROS-free, like the
rest of the core. Format and outputs: ``docs/campaigns.md``.
"""

from spacecraft_fdi.campaign.spec import Campaign, FdiSetup, RunSpec, load_campaign

__all__ = ["Campaign", "FdiSetup", "RunSpec", "load_campaign"]

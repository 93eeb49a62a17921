"""Campaigns: many seeded runs on dask.distributed and their diagnosis statistics (layer 5.5).

- :mod:`ftcnet.campaign.spec`: the campaign spec (base scenario, cases, axes, random
  draws, derived values, constraints) and its expansion into a validated plan.
- :mod:`ftcnet.campaign.expressions`: the safe expressions of ``derive`` and ``require``.
- :mod:`ftcnet.campaign.worker`: one run in a worker: simulate, score, flatten a row.
- :mod:`ftcnet.campaign.runner`: the plan on a Dask cluster, rows stored in batches.
- :mod:`ftcnet.campaign.store`: the Parquet dataset of a campaign folder.
- :mod:`ftcnet.campaign.report`: detection, isolation, classification, J change and
  the threshold study; figures, Markdown and CSV.

The package runs the engine (:mod:`ftcnet.sim`) and the scoring (:mod:`ftcnet.analysis`),
so it sits above both and below the command line.
"""

from __future__ import annotations

from ftcnet.campaign.spec import (
    CampaignError,
    CampaignSpec,
    PlannedRun,
    load_campaign,
    run_key,
    shipped_campaigns,
)

__all__ = [
    "CampaignError",
    "CampaignSpec",
    "PlannedRun",
    "load_campaign",
    "run_key",
    "shipped_campaigns",
]

"""Campaigns: many runs of one base scenario, each axis varied, on a local pool or Ray.

    from scenarios.campaign import load_campaign, run_campaign

    campaign = load_campaign("stand", ["seed=1,2,3", "duration=1.0"])
    result = run_campaign(campaign, "logs/stand-seeds", workers=2, quiet=True)
    print(result.summary["passed"], result.rows[0]["utilisation_max"])

``boundwalk sweep SPEC`` is the command (``scenarios.campaign.command``). A campaign file
(``scenarios.campaign.spec``) names the base scenario, fixed changes and the axes (lists, ranges,
random samples with their own seed); every run is a normal run directory under
``<out>/runs/<id>/``; the results are a table (Parquet, CSV), campaign.json and figures.
"""

from scenarios.campaign.command import add_commands
from scenarios.campaign.driver import CampaignResult, run_campaign
from scenarios.campaign.spec import Campaign, CampaignError, RunSpec, expand, load_campaign
from scenarios.campaign.worker import RunTask, execute

__all__ = ["Campaign", "CampaignError", "CampaignResult", "RunSpec", "RunTask", "add_commands",
           "execute", "expand", "load_campaign", "run_campaign"]

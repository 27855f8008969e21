"""Every endpoint of the service through the Python client openapi-python-client generated from
its /openapi.json (server/tests/client.rs generates it, starts the service and runs this).

Usage: check_client.py BASE_URL CAMPAIGN STABILITY (the two documents' JSON). Prints one JSON object of what each call answered, which the
Rust test compares with the same documents run in process; any call that does not answer what
its operation declares raises, and the script exits non-zero.
"""

import json
import sys
import time

from slosh_client import Client
from slosh_client.api.slosh import (
    campaign_figure,
    campaign_runs_table,
    cancel_campaign,
    campaign_status,
    compare,
    danger_zone,
    example,
    examples,
    health,
    models,
    simulate,
    stability,
    start_campaign,
    tank,
    terms,
)
from slosh_client.models import (
    CampaignDocument,
    CompareAnswer,
    CompareDocument,
    DangerZoneAnswer,
    DangerZoneDocument,
    Problem,
    Scenario,
    SimulationResult,
    StabilityAnswer,
    StabilityDocument,
    TankAnswer,
    TankDocument,
)

client = Client(base_url=sys.argv[1], timeout=120.0, raise_on_unexpected_status=True)
report = {}


def answered(kind, value):
    """The value, which must be of the operation's declared answer type."""
    if not isinstance(value, kind):
        raise SystemExit(f"expected {kind.__name__}, got {value!r}")
    return value


def document(name):
    """A bundled example's document, from GET /v1/examples/{name}."""
    return example.sync(name, client=client).to_dict()


# The read-only routes.
h = health.sync(client=client)
report["health"] = {"status": h.status, "workers": h.workers, "max_samples": h.limits.max_samples}
report["terms"] = [t.name for t in terms.sync(client=client).terms]
report["models"] = [v.name for v in models.sync(client=client).variants]
report["examples"] = [e.name for e in examples.sync(client=client)]

# Simulate: the bundled fixed-mode lander, and a refused document.
r = answered(SimulationResult, simulate.sync(client=client, body=Scenario.from_dict(document("fixed-modes"))))
report["simulate"] = {
    "samples": len(r.t),
    "final_rates": r.rates[-1],
    "peak_rate": r.summary.peak_rate,
}
bad = document("fixed-modes")
bad["vehicle"]["mass"] = -1.0
p = simulate.sync_detailed(client=client, body=Scenario.from_dict(bad))
answered(Problem, p.parsed)
report["refused"] = {"status": p.status_code, "pointer": p.parsed.errors[0].pointer}

# Compare, danger zone, tank.
c = answered(CompareAnswer, compare.sync(client=client, body=CompareDocument.from_dict(document("compare"))))
report["compare"] = {v.label: v.score for v in c.variants}
d = answered(DangerZoneAnswer, danger_zone.sync(client=client, body=DangerZoneDocument.from_dict(document("danger-zone"))))
report["danger_zone"] = {
    "required_damping_ratio": d.modes[0].required_damping_ratio,
    "margin": d.modes[0].margin,
}
t = answered(TankAnswer, tank.sync(client=client, body=TankDocument.from_dict(document("tank"))))
report["tank"] = {"fills": len(t.fills), "first_frequency": t.fills[0].modes[0].frequency}

# The stability of the attitude loop.
s = answered(StabilityAnswer, stability.sync(client=client, body=StabilityDocument.from_dict(json.loads(sys.argv[3]))))
report["stability"] = {
    "phase_margins": [p.margin_deg for p in s.margins.phase],
    "eigenvalues": [[e.re, e.im] for e in s.eigenvalues],
    "model_shape": [len(s.model.additional_properties["A"]), len(s.model.additional_properties["D"][0])],
}

# A campaign as a job: start it, poll it to its answer; a second one is cancelled.
campaign = json.loads(sys.argv[2])
job = start_campaign.sync(client=client, body=CampaignDocument.from_dict(campaign))
for _ in range(600):
    status = campaign_status.sync(job.id, client=client)
    if status.status in ("done", "failed", "cancelled"):
        break
    time.sleep(0.1)
report["campaign"] = {
    "status": status.status,
    "runs": status.runs,
    "completed": status.completed,
    "peak_rate_mean": status.answer.statistics.additional_properties["peak_rate"].mean,
}
table = campaign_runs_table.sync_detailed(job.id, client=client)
assert table.status_code == 200, table.status_code
report["campaign"]["table"] = {"bytes": len(table.content), "magic": table.content[:4].decode()}
figure = campaign_figure.sync_detailed(job.id, client=client)
assert figure.status_code == 200 and figure.content.startswith(b"<svg"), figure.status_code
waited = campaign_status.sync(job.id, client=client, wait=0.5)
assert waited.status == "done", waited.status
job = start_campaign.sync(client=client, body=CampaignDocument.from_dict(campaign))
cancelled = cancel_campaign.sync_detailed(job.id, client=client)
gone = campaign_status.sync_detailed(job.id, client=client)
report["cancel"] = {"status": cancelled.status_code, "then": gone.status_code}

print(json.dumps(report))

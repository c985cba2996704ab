"""
A sweep on a dask cluster
=========================

The critical rebound thrust over robot size, serially and on dask.

Any list of cases runs through a *case kind* (a picklable callable
``inputs -> outputs``) with :func:`mhrtrajopt.sweep.engine.run_sweep`: on a
local process pool, serially, or on a ``dask.distributed.Client`` (install the
``distributed`` extra). The same cases give the same records wherever they
run. Here a small local cluster stands in for a real one; point the Client at
your scheduler's address instead.

Run: ``python examples/dask_sweep.py``
"""

from mhrtrajopt.studies.map_cases import CriticalTWRCase
from mhrtrajopt.sweep.engine import run_sweep
from mhrtrajopt.model import R1


def main() -> dict:
    cases = [{"m_total": m, "body_fraction": 0.84} for m in (0.3, 0.7, 1.5, 3.0)]
    kind = CriticalTWRCase(R1, height=0.25)
    serial = run_sweep(cases, kind, workers=1, progress=False)
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        on_dask = run_sweep(cases, kind, executor=client, progress=False)
    for record in on_dask.records:
        print(f"m_T = {record.inputs['m_total']:4.1f} kg: critical alpha_r* = "
              f"{100 * record.outputs['alpha_r']:.2f} % ({record.status.value})")
    rows = lambda result: [(r.status.value, r.outputs.get("alpha_r")) for r in result.records]  # noqa: E731
    return {"serial": rows(serial), "dask": rows(on_dask)}


if __name__ == "__main__":
    main()

# docs/results.md, issue 21 fifth session: the route tasks at 8x (4,000 x 6, meso, the hour of 8x's first 900 s), seeds 1-3:
# the hour's setting (HOUR8X_SET of the fourth session: 8 columns, 1 % gap, LP start, exhaustive <= 8 stops) rerun as base8,
# max_vehicles_per_request 30 -> 15 (k15) and the trip budget max_candidates_per_vehicle 200 -> 100 (b100).
# The hour's request table of bench_end_to_end.py --hour8x (9,798 OD pairs of the real half hour, uniform in [0, 3600) s, seed 1):
python -c "import sys; sys.path.insert(0,'benchmarks'); from pathlib import Path; import bench_end_to_end as b; o=Path('runs/i21s4'); o.mkdir(parents=True, exist_ok=True); b.resample_hour(b.real_trips(o)[0], o, 9798, 1, 3600.0)"
T=$PWD/runs/i21s4/manhattan-hour-9798-seed1.requests.parquet
COMMON="--set fleet.size=4000 --set fleet.capacity=6 --set requests.scale=8 --set sumo.mesosim=true --set dispatcher.name=rtv --set dispatcher.ilp_max_columns_per_vehicle=8 --set dispatcher.mip_rel_gap=0.01 --set dispatcher.ilp_lp_start=true --set dispatcher.exhaustive_max_stops=8 --set dispatcher.time_limit_s=600 --set scenario.horizon_s=900 --set requests.file=$T"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 3 --workers 2 $COMMON --set 'build.recipe=""' --out runs/i21s5/A \
 --variant "base8:dispatcher.exhaustive_max_stops=8" \
 --variant "k15:dispatcher.max_vehicles_per_request=15" \
 --variant "b100:dispatcher.max_candidates_per_vehicle=100"
python -m sumo_ridepool doc-tables --store runs/i21s5/A docs/sweeps/i21-8x-routetasks
python benchmarks/sweep_dispatch_cpu.py runs/i21s5/A --baseline base8 --until-s 900 --counts n_route_tasks n_trips n_rv_edges trip_budget_hits
# CPU (/usr/bin/time): 947.52 s user + 22.84 s system, 21:13.52 wall (9 runs, two at a time; load average 0.9 at the start, 5-7.3 during, 5.0 at the end)

# docs/results.md, issue 21 fourth session: single dispatcher levers at 8x (4,000 x 6, meso, the hour of 8x's first 900 s), seeds 2-3.
# The hour's request table of bench_end_to_end.py --hour8x (9,798 OD pairs of the real half hour, uniform in [0, 3600) s, seed 1):
python -c "import sys; sys.path.insert(0,'benchmarks'); from pathlib import Path; import bench_end_to_end as b; o=Path('runs/i21s4'); o.mkdir(parents=True, exist_ok=True); b.resample_hour(b.real_trips(o)[0], o, 9798, 1, 3600.0)"
T=$PWD/runs/i21s4/manhattan-hour-9798-seed1.requests.parquet
# the hour of 8x's settings (HOUR8X_SET before this session) on its first 900 s; time_limit_s=600 keeps the load from cutting a solve (0 hits in every run)
COMMON="--set fleet.size=4000 --set fleet.capacity=6 --set requests.scale=8 --set sumo.mesosim=true --set dispatcher.name=rtv --set dispatcher.ilp_max_columns_per_vehicle=15 --set dispatcher.mip_rel_gap=0.002 --set dispatcher.ilp_lp_start=true --set dispatcher.time_limit_s=600 --set scenario.horizon_s=900 --set requests.file=$T"
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 2 --set scenario.seed=2 --workers 2 $COMMON --set 'build.recipe=""' --out runs/i21s4/S23 \
 --variant "base:dispatcher.exhaustive_max_stops=10" --variant "stops9:dispatcher.exhaustive_max_stops=9" \
 --variant "cols10:dispatcher.ilp_max_columns_per_vehicle=10" --variant "gap005:dispatcher.mip_rel_gap=0.005"
python -m sumo_ridepool doc-tables --store runs/i21s4/S23 docs/sweeps/i21-8x-seeds2-3
# CPU (/usr/bin/time): 1212.95 s user + 18.72 s system, 24:22.98 wall (8 runs, 2 at a time; load average 5.7-7.7)

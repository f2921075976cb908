# docs/results.md, issue 21 eighth session: dispatcher.ilp_tie_break off vs on, Manhattan shipped 30 min (1,000 x 3, micro mover), seeds 1-5.
# Run at commit 622dc61 (tie-break off by default then; both values set explicitly here), nice'd, 1 worker,
# load average 1.0-3.5 (other engineers' runs beside): 9 min 9 s wall, 411.8 s CPU (user + system).
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --seeds 5 --workers 1 --out sweeps/i21-tiebreak-seeds1-5 \
 --variant "off:dispatcher.ilp_tie_break=false" --variant "on:dispatcher.ilp_tie_break=true"
python -m sumo_ridepool doc-tables --store sweeps/i21-tiebreak-seeds1-5 docs/sweeps/i21-tiebreak-seeds1-5
python benchmarks/sweep_dispatch_cpu.py sweeps/i21-tiebreak-seeds1-5 --by variant --baseline off --stages ilp --until-s 1800   # dispatch CPU (the epochs are not stored)

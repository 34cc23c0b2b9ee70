#!/usr/bin/env bash
# One GPU session (see docs/gpu.md): checks the machine, then runs the GPU benchmarks and
# full-size scenes, writing everything under $OUT (default ./out/gpu). Usage, on the GPU machine:
#   export PYTHONPATH=$PWD/.gpu/site:$PWD && bash brush_sim/bench/gpu_session.sh STAGE...
# Stages: check, mechanics, run-short, fidelity, grid. Each is time-limited so one hang cannot eat the lease.
set -u
DEST=${OUT:-out/gpu}            # one tarball of results: easy to copy off a leased machine
OUT=${WORK:-out/gpu_work}; mkdir -p "$OUT" "$DEST"  # work folder; results go into one tarball in $DEST
export PYTHONUNBUFFERED=1
PY=${PY:-python3}
log() { echo "== $(date -u +%H:%M:%S) $*"; }
for stage in "$@"; do
  case "$stage" in
    check)
      log check
      nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
      $PY -c "import numpy, warp as wp; wp.init(); print('numpy', numpy.__version__, 'warp', wp.__version__, wp.get_cuda_devices())"
      for m in scipy matplotlib yaml pydantic tqdm; do $PY -c "import $m; print('$m', getattr($m, '__version__', '?'))" 2>&1 | tail -1; done
      ;;
    mechanics)
      log bench mechanics
      timeout 300 $PY -m brush_sim.cli bench mechanics --device cuda --skip-accuracy --results "$OUT/benchmarks_gpu.md"
      ;;
    run-short)
      log "run seed1 full tool, 4 ms sim time"
      timeout 400 $PY -m brush_sim.cli run seed1_round_brush --device cuda --max-time 0.004 --no-plots \
        --out "$OUT/run_short" ${CLAMPS:+--clamps $CLAMPS}
      cp "$OUT/run_short/summary.json" "$OUT/run_short_summary.json" 2>/dev/null
      ;;
    fidelity)
      log bench fidelity full tool
      timeout 500 $PY -m brush_sim.cli bench fidelity --device cuda --filaments 4094 --results "$OUT/benchmarks_gpu.md" --plot "$OUT/fidelity_gpu.png"
      ;;
    *) echo "unknown stage $stage" ;;
  esac
done
log done
tar czf "$DEST/gpu_results.tgz" -C "$OUT" . && ls -la "$DEST"

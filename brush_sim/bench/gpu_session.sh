#!/usr/bin/env bash
# One GPU session (see docs/gpu.md): checks the machine, then runs the GPU benchmarks and
# full-size scenes, writing everything under $OUT (default ./out/gpu). Usage, on the GPU machine:
#   export PYTHONPATH=$PWD/.gpu/site:$PWD && bash brush_sim/bench/gpu_session.sh STAGE...
# Stages: check, mechanics, run-short, fidelity, sweep2, cup, cup-time, contacts, grid, grid-patterns, peak, tb, rev2. Each is time-limited so
# one hang cannot eat the lease. grid / grid-patterns: the seed-1 grid on the full tool, one revolution of dwell
# after the approach (MEASURED=clamps.csv for the measured-like pattern).
set -u
DEST=${OUT:-out/gpu}            # one tarball of results: easy to copy off a leased machine
OUT=${WORK:-out/gpu_work}; mkdir -p "$OUT" "$DEST"  # work folder; results go into one tarball in $DEST
export PYTHONUNBUFFERED=1
PY=${PY:-python3}
log() { echo "== $(date -u +%H:%M:%S) $*"; }
# grid_point NAME LIMIT_S --set ...: one revolution of dwell (pi d_b / v_b; DWELL= to override) after the approach; stops at the
# end of the dwell (the retract is not simulated); summary and maps under $OUT/grid/NAME
grid_point() {
  local name=$1 limit=$2; shift 2
  mkdir -p "$OUT/grid"
  local v; v=$(echo "$@" | sed -n 's/.*brushing_velocity=\([0-9.]*\).*/\1/p')
  local dwell; dwell=${DWELL:-$($PY -c "import math; print(math.pi * 0.150 / $v)")}
  local end; end=$($PY -c "
from brush_sim.scene import load_scene; from brush_sim.process import program_from_scene
import sys; ov = [a for a in sys.argv[1:] if a != '--set'] + ['process.dwell=$dwell']
print(program_from_scene(load_scene('seed1_round_brush', overrides=ov)).dwell_window[1])" "$@")
  log "grid $name: dwell $dwell s, end $end s"
  timeout "$limit" $PY -m brush_sim.cli run seed1_round_brush --device cuda --no-plots --out "$OUT/grid/$name" \
    --set process.dwell=$dwell --max-time "$end" "$@" > "$OUT/grid/$name.log" 2>&1
  echo "rc $? $(tail -c 300 "$OUT/grid/$name.log" | tr '\r' '\n' | tail -2)"
}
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
    cup)
      # seed 2's process as the scene runs it (brush_sim/scenes/seed2_cup_brush.yaml: 2 um, mu 0.15, tufts
      # excluded; the passes of 0.283 s each as the seed's, pass 1 from 0.0212 s, pass 2 from 0.348 s,
      # 0.633 s of sim time in all) at the five speeds, dt = 0.45 dt_crit = 1.115e-7 s: 5.7 M steps each,
      # so all five fit in 4.7 min at 10 us/step and 7.1 min at 15 (110 s each: up to 19 us/step). The
      # scene stays inside the health bounds on the CPU (no pair-list rebuild in its first 30 ms);
      # --keep-going records a bound crossed later instead of stopping.
      # Seed 2's own 1 mm / mu 0.44 jams and snaps through (docs/stability.md): not run here.
      # the plate is flat on both passes: seed 2's bumpy part (three 4 mm holes, 1 mm deep, along pass 1:
      # HOLES=1) jams the rods. A tip over a hole relaxes a few um below the rim (5 um measured at 300 rpm)
      # and can leave only by compressing its rod, a stiff column at this tilt (9.6 MN/m), by as much:
      # the tip is caught at the rim, moves with the part, and the root stress climbs past the brass
      # yield within 0.1 ms of reaching the first hole (639 -> 1477 MPa over 1.25 ms at 300 rpm; the
      # same mesh without holes stays at 76-86 MPa). docs/stability.md, "The cup brush (seed 2)".
      HOLE_SET='[{kind: hole, center: [-0.0175, -0.01034], width: 0.004, depth: 0.001}, {kind: hole, center: [0.0, -0.01034], width: 0.004, depth: 0.001}, {kind: hole, center: [0.0175, -0.01034], width: 0.004, depth: 0.001}]'
      WP=()
      [ -n "${HOLES:-}" ] && WP=(--set workpiece.kind=heightfield --set workpiece.heightfield.pitch=0.00025 \
        --set "workpiece.heightfield.features=$HOLE_SET")
      # RPMS="300 900": a subset; CUP_DEVICE=cpu runs them on the CPU (about 120 us/step, 12 min per speed on
      # one core: one process per speed in parallel), CUP_S the per-speed limit
      for rpm in ${RPMS:-300 450 600 750 900}; do
        log "cup brush, seed 2 process, $rpm rpm"
        w=$($PY -c "import math; print($rpm * 2 * math.pi / 60)")
        timeout ${CUP_S:-110} $PY -m brush_sim.cli run seed2_cup_brush --device ${CUP_DEVICE:-cuda} --keep-going --no-plots \
          --set process.spindle_speed=$w "${WP[@]}" --out "$OUT/cup_$rpm"
        cp "$OUT/cup_$rpm/summary.json" "$OUT/cup_${rpm}_summary.json" 2>/dev/null || echo "cup $rpm rpm: no summary (timeout?)"
      done
      ls "$OUT"/cup_*_summary.json >/dev/null 2>&1 && timeout 60 $PY -m brush_sim.cli bench seed2 "$OUT"/cup_*_summary.json \
        --results "$OUT/benchmarks_gpu.md" --plot "$OUT/seed2_comparison.png"
      ;;
    cup-time)
      # the cup brush's step cost on this card: seed 2's scene at 600 rpm for 50 ms of sim time (~450k steps)
      log "cup brush step cost, 600 rpm, 50 ms"
      timeout 200 $PY -m brush_sim.cli run seed2_cup_brush --device cuda --keep-going --no-plots --max-time 0.05 \
        --set process.spindle_speed=62.83 --out "$OUT/cup_time" > "$OUT/cup_time.log" 2>&1
      echo "rc $? $(tail -c 400 "$OUT/cup_time.log" | tr '\r' '\n' | tail -3)"
      ;;
    sweep2)
      # two seed-1 grid points (v_b 10, 20 m/s at a_e 2 mm) on the full tool, through the sweep path
      # (per-point task, results table with provenance). This machine has no ray and no package index,
      # and the cp312 manylinux ray wheel (ray 2.60.0: 79.3 MB; 82.8 MB with its dependencies) does not
      # fit one 64 MiB transfer, so the local pool engine runs it; the Ray engine runs too where ray is
      # importable. docs/studies.md
      log "sweep: 2 seed-1 grid points, full tool, one GPU, ${SWEEP_MAX_TIME:-0.004} s sim time each"
      SW="seed1_round_brush --grid process.brushing_velocity=10,20 --grid process.infeed=0.002 --device cuda
          --max-time ${SWEEP_MAX_TIME:-0.004} --no-plots ${CLAMPS:+--clamps $CLAMPS}"
      timeout 500 $PY -m brush_sim.cli sweep $SW --engine pool --out "$OUT/sweep2" \
        --results "$OUT/benchmarks_gpu.md"
      if $PY -c "import ray" 2>/dev/null; then
        timeout 500 $PY -m brush_sim.cli sweep $SW --engine ray --out "$OUT/sweep2_ray" \
          --results "$OUT/benchmarks_gpu.md"
      else
        echo "no ray on this machine: the Ray engine was not run (pool only)"
      fi
      ;;
    contacts)
      # the substep folded (now) and separate (one kernel per term, before), side by side on one card:
      # seed-1 tool with the pair list (csr: the refresh rebuild; csr-scan: the two-pass rebuild before;
      # add csr-gather for full one-pass rebuilds), plate only (off), the cup brush (cup); add slots for
      # the slot table. Kernels/step, us/step, health check cost, the per-kernel profile and the rebuild
      # line (rebuilds/1000 steps, us/rebuild, tests/rebuild) per row.
      # CONTACTS_SET=model.verlet_skin=0.0004 times another skin; SEQUENCES=folded halves the stage
      log "bench contacts: folded vs separate substep, full tool (csr, csr-scan, off) and cup brush"
      timeout 600 $PY -m brush_sim.bench.contacts --device cuda --variants ${VARIANTS:-csr,csr-scan,off,cup} \
        --sequences ${SEQUENCES:-folded,separate} --steps ${STEPS:-20000} --block-dim ${BLOCK_DIM:-256} \
        ${CONTACTS_SET:+--set $CONTACTS_SET} --results "$OUT/benchmarks_gpu.md" \
        --json "$OUT/contacts.json"
      ;;
    grid)
      # the seed's two pressure cases first, then the rest of the 3 x 3 grid
      # GRID="30 0.001,10 0.003" runs a subset (v_b a_e pairs, comma separated), e.g. to split the grid over two calls
      IFS=, read -ra pts <<< "${GRID:-30 0.001,10 0.003,20 0.002,10 0.001,30 0.003,20 0.001,10 0.002,30 0.002,20 0.003}"
      for va in "${pts[@]}"; do
        set -- $va
        grid_point "rsa_v$1_a$2" 150 --set process.brushing_velocity=$1 --set process.infeed=$2
      done
      ;;
    peak)
      # is the striking case's p_n peak an averaging-time effect? v_b 30 m/s, a_e 1 mm over the seed's
      # brushing time t_b = 0.114 s (7.3 revolutions) instead of one revolution (the grid point)
      DWELL=0.114 grid_point "rsa_v30_a0.001_tb" 200 --set process.brushing_velocity=30 --set process.infeed=0.001
      ;;
    tb)
      # grid points over the seed's brushing time t_b = 0.114 s instead of one revolution: the force
      # settles only from the second revolution (30 m/s, 1 mm: 87-93 N in the first, 153 N after);
      # TB="10 0.003,10 0.001" (v_b a_e pairs) picks the points, 150 s each
      IFS=, read -ra pts <<< "${TB:-10 0.003,10 0.001,20 0.001}"
      for va in "${pts[@]}"; do
        set -- $va
        DWELL=0.114 grid_point "rsa_v$1_a$2_tb" ${TB_S:-150} --set process.brushing_velocity=$1 --set process.infeed=$2
      done
      ;;
    rev2)
      # what raises the force after the first revolution (30 m/s, 1 mm, two revolutions of dwell): the
      # same run without inter-filament contact, and with it but frictionless between filaments
      DWELL=0.0314159 grid_point "rev2_inter_off" 60 --set process.brushing_velocity=30 --set process.infeed=0.001 \
        --set effects.inter_filament_contact=off
      DWELL=0.0314159 grid_point "rev2_mu_f0" 90 --set process.brushing_velocity=30 --set process.infeed=0.001 \
        --set model.friction_filament=0
      ;;
    grid-patterns)
      [ -n "${MEASURED:-}" ] && for va in "10 0.003" "30 0.001"; do set -- $va
        grid_point "measured_v$1_a$2" 150 --set process.brushing_velocity=$1 --set process.infeed=$2 \
          --set tool.pattern.model=measured --set tool.pattern.file="$MEASURED"
      done
      grid_point "square_v30_a0.001" 100 --set process.brushing_velocity=30 --set process.infeed=0.001 \
        --set tool.pattern.model=square
      ;;
    *) echo "unknown stage $stage" ;;
  esac
done
log done
tar czf "$DEST/gpu_results.tgz" -C "$OUT" . && ls -la "$DEST"

"""The contact, workpiece and sensor kernels compile for CUDA (NVRTC -> PTX, sm_90: H100/H200).

The CUDA path cannot run on the CPU machines; compiling it here makes a construct that is valid
only on CPU fail in CI rather than first on the GPU machine.
"""

from __future__ import annotations

import os

import pytest


def test_contact_kernels_compile_for_cuda(tmp_path_factory):
    import warp as wp

    from brush_sim.dem import kernels_contact, kernels_sensor, kernels_workpiece, workpieces

    wp.init()
    out_dir = os.path.join(wp.config.kernel_cache_dir or str(tmp_path_factory.mktemp("aot")), "aot_sm90")
    for module in (kernels_contact, kernels_workpiece, kernels_sensor, workpieces):
        try:
            paths = wp.compile_aot_module(module, device=None, arch=90, module_dir=out_dir, use_ptx=True)
        except RuntimeError as exc:  # pragma: no cover - a Warp build without NVRTC
            pytest.skip(f"no CUDA compiler in this Warp build: {exc}")
        assert paths and all(os.path.getsize(p) > 0 for p in paths)

"""The contact, workpiece, sensor and rod kernels compile for CUDA (NVRTC -> PTX, sm_90: H100/H200).

The CUDA path cannot run on the CPU machines; compiling it here makes a construct that is valid
only on CPU fail in CI rather than first on the GPU machine.
"""

from __future__ import annotations

import os

import pytest


def test_contact_kernels_compile_for_cuda(tmp_path_factory):
    import warp as wp

    from brush_sim.dem import effects, kernels_contact, kernels_fpairs, kernels_rod, kernels_sensor, kernels_workpiece

    from warp._src import context as warp_context

    wp.init()
    runtime = warp_context.runtime  # set by wp.init()
    # skip only for a Warp build without NVRTC for sm_90; a kernel that fails to generate or compile
    # raises RuntimeError (WarpCodegenError is one) and must fail this test, not skip it
    if runtime.toolkit_version is None or 90 not in runtime.nvrtc_supported_archs:  # pragma: no cover
        pytest.skip("this Warp build has no NVRTC for sm_90")
    out_dir = os.path.join(wp.config.kernel_cache_dir or str(tmp_path_factory.mktemp("aot")), "aot_sm90")
    # the rod kernels with the folded terms (kernels_terms: gravity, air drag, workpiece contact,
    # rebuild check) inlined live in modules of their own, one per variant (kernels_rod.ROD_KERNELS)
    rod = [k.module for v in kernels_rod.ROD_KERNELS.values() for k in (v.step, v.integrate, v.walk)]
    for module in (kernels_contact, kernels_fpairs, kernels_workpiece, kernels_sensor, kernels_rod, effects, *rod):
        paths = wp.compile_aot_module(module, device=None, arch=90, module_dir=out_dir, use_ptx=True)
        assert paths and all(os.path.getsize(p) > 0 for p in paths)


def test_rod_kernel_parameters_fit_the_cuda_parameter_space():
    """A CUDA launch passes at most 4096 bytes of parameters (without the large-parameter opt-in):
    the rod kernels take the rod, two state buffers, the control and the folded terms (which hold
    the workpiece geometry, contact law and sensor arrays) by value."""
    import ctypes

    from brush_sim.dem import kernels_rod as kr
    from brush_sim.dem import kernels_terms as kt

    size = sum(ctypes.sizeof(s.ctype) for s in (kr.RodArrays, kr.BodyArrays, kr.BodyArrays, kr.ControlArrays,
                                                  kt.ElementTerms)) + 4  # + dt
    assert size <= 4096, f"step_filaments parameters: {size} B"

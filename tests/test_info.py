"""info: how this CPU runs bfloat16, read from its flags, and the note that advises fp32."""

from diffusebot_cli.info import bf16_note, cpu_bf16, resolve_precision


def _cpuinfo(tmp_path, flags, name="cpuinfo"):
    path = tmp_path / name
    path.write_text(f"processor\t: 0\nmodel name\t: test\nflags\t\t: {flags}\n\nprocessor\t: 1\nflags\t\t: {flags}\n")
    return path


def test_bf16_is_native_only_with_its_instructions(tmp_path):
    assert cpu_bf16(_cpuinfo(tmp_path, "fpu sse2 avx2 avx512f amx_tile amx_bf16 avx512_bf16")) == "native (AMX)"
    assert cpu_bf16(_cpuinfo(tmp_path, "fpu sse2 avx2 avx512f avx512_bf16")) == "native (AVX512-BF16)"
    # AVX-512 alone (Skylake) and AVX2 (most AMD EPYC here) have no bfloat16 dot products
    assert cpu_bf16(_cpuinfo(tmp_path, "fpu sse2 avx2 avx512f avx512bw")) == "emulated"
    assert cpu_bf16(_cpuinfo(tmp_path, "fpu sse2 avx2")) == "emulated"
    assert cpu_bf16(tmp_path / "missing") == "unknown"


def test_the_note_advises_fp32_only_for_bf16_on_an_emulating_cpu(tmp_path):
    emulated, native = _cpuinfo(tmp_path, "avx2", "emulated"), _cpuinfo(tmp_path, "avx2 amx_bf16", "native")
    assert "--set prior.precision=fp32" in bf16_note("bf16", emulated)
    assert bf16_note("fp32", emulated) is None
    assert bf16_note("bf16", native) is None
    assert bf16_note("bf16", tmp_path / "missing") is None


def test_auto_precision_is_bf16_only_where_the_cpu_has_its_instructions(tmp_path):
    emulated, native = _cpuinfo(tmp_path, "avx2", "emulated"), _cpuinfo(tmp_path, "avx2 amx_bf16", "native")
    assert resolve_precision("auto", "cpu", native) == "bf16"
    assert resolve_precision("auto", "cpu", emulated) == "fp32"
    assert resolve_precision("auto", "cpu", tmp_path / "missing") == "fp32"
    for asked in ("bf16", "fp32"):
        assert resolve_precision(asked, "cpu", emulated) == asked == resolve_precision(asked, "cpu", native)

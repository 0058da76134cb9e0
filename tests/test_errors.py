"""Errors name a setting the library's way in a library call and the CLI's way on the command line."""

import pytest

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.generate import generate_samples
from tests.conftest import assert_one_line_error


def test_a_setting_reads_as_its_name_in_the_library_and_as_its_flag_on_the_command_line():
    err = DiffusebotError("`spacing_mm` (0.5) must exceed twice `beam_mm` (0.4); see `n`")
    assert str(err) == "spacing_mm (0.5) must exceed twice beam_mm (0.4); see n"
    assert err.for_cli() == "--spacing-mm (0.5) must exceed twice --beam-mm (0.4); see --n"


def test_a_library_call_names_the_setting_and_the_cli_the_flag(run_cli, tmp_path):
    with pytest.raises(DiffusebotError, match="^n must be in 1.."):
        generate_samples(task="crawling", n=0)
    assert_one_line_error(run_cli("generate", "--task", "crawling", "--n", "0", "-o", tmp_path / "s.h5"), "--n must be in 1..")

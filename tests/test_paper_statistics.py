"""ricecal.paper.statistics: a campaign's PB and CCD tables beside the paper's Tables 5 and 9."""

from __future__ import annotations

import pandas as pd
import pytest

from ricecal.errors import InputError
from ricecal.paper.statistics import BESIDE_NAME, markdown, table5_beside, table9_beside, write_beside


def test_table5_and_table9_are_the_papers_printed_numbers(tmp_path):
    eff = pd.DataFrame({"factor": ["X5", "X6"], "effect": [1.2, 5.0], "ss": [7.2, 125.0], "p": [0.01, 3e-6]})
    t5 = table5_beside(eff, "HWR")
    assert list(t5["effect paper"]) == [4.946, 14.516] and list(t5["SS paper"]) == [122.31, 1053.57]
    assert list(table5_beside(eff, "DWR")["p paper"]) == [0.0003, 0.0001]
    an = pd.DataFrame({"source": ["Model", "X5^2", "Lack of fit"], "df": [5, 1, 3], "ss": [20.0, 0.4, 0.3],
                       "p": [1e-5, 0.2, 0.6]})
    t9 = table9_beside(an, "DWR")
    assert list(t9["SS paper"]) == [30.42, 1.11, 0.43] and list(t9["p paper"]) == [0.0001, 0.0289, 0.4990]
    md = markdown(t9)
    assert "| Model | 5 | 5 | 20 | 30.42 | <0.0001 | <0.0001 |" in md
    with pytest.raises(InputError):
        table5_beside(eff, "basmati")
    assert write_beside(tmp_path, "HWR") is None                      # no stage yet: nothing written
    eff.to_csv(tmp_path / "screening_effects.csv", index=False)
    text = write_beside(tmp_path, "HWR").read_text()
    assert (tmp_path / BESIDE_NAME).is_file() and "Table 5" in text and "Table 9" not in text

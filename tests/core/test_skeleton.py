"""core.model.skeleton: the ``Model`` lookups name what they could not find."""

from __future__ import annotations

import pytest

from helpers import HUMAN, chain_model
from core.errors import ModelError


def test_lookup_errors_name_the_missing_thing():
    with pytest.raises(ModelError, match="no joint 'tail'"):
        HUMAN.joint_index("tail")
    with pytest.raises(ModelError, match="no segment 'tail'"):
        HUMAN.segment("tail")
    with pytest.raises(ModelError, match="'tail'"):
        HUMAN.with_lengths({"tail": 3})
    m = chain_model([1, 1], closing_length=1)
    with pytest.raises(ModelError, match="'close' closes a loop"):
        m.tree_index("close")

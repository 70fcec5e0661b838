"""The code tables: keys, groups, and that every entry has someone to handle it."""

from __future__ import annotations

import pytest

from controller.nc import Dialect
from controller.nc.gcodes import G_TABLES, M_CODES, SINUMERIK_KEYWORDS, g
from controller.nc.resolve import G_GROUP_HANDLERS, KEYWORD_HANDLERS
from controller.nc.sorting import SORTING_GROUPS


def test_g_code_keys():
    assert (g(5.1), g(642), g(0), g(92.1)) == (51, 6420, 0, 921)


@pytest.mark.parametrize("dialect", list(Dialect))
def test_every_group_is_sorted_away_or_has_a_handler(dialect):
    groups = {group for group, _ in G_TABLES[dialect].values()}
    assert groups <= SORTING_GROUPS | set(G_GROUP_HANDLERS)


def test_every_handler_group_is_used_by_some_table():
    used = {group for table in G_TABLES.values() for group, _ in table.values()}
    assert set(G_GROUP_HANDLERS) <= used


def test_every_modelled_keyword_has_a_handler():
    modelled = {name for name, (kind, _) in SINUMERIK_KEYWORDS.items() if kind == "modal"}
    assert modelled <= set(KEYWORD_HANDLERS)


def test_m_code_kinds_are_the_ones_the_reader_knows():
    assert {kind for kind, _ in M_CODES.values()} == {"stop", "event", "spindle", "end", "call", "return"}


def test_dialect_iso_flag():
    assert [d.iso for d in (Dialect.SINUMERIK, Dialect.FANUC, Dialect.LINUXCNC)] == [False, True, True]

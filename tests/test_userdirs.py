"""The user's data folder (planner_core.userdirs): the platform's, and the move of ~/.aerial-pnp."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest

from planner_core import userdirs
from planner_core.userdirs import legacy_data_dir, platform_data_dir, user_data_dir


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    monkeypatch.setattr(userdirs, "_said", set())


@pytest.mark.parametrize(
    "platform, env, expected",
    [
        ("linux", {}, "H/.local/share/aerial-pnp"),
        ("linux", {"XDG_DATA_HOME": "/xdg"}, "/xdg/aerial-pnp"),
        (
            "linux",
            {"XDG_DATA_HOME": "relative"},
            "H/.local/share/aerial-pnp",
        ),  # the XDG spec: absolute only
        ("freebsd13", {"XDG_DATA_HOME": ""}, "H/.local/share/aerial-pnp"),
        ("darwin", {"XDG_DATA_HOME": "/xdg"}, "H/Library/Application Support/aerial-pnp"),
        ("win32", {"APPDATA": "/appdata"}, "/appdata/aerial-pnp"),
        ("win32", {}, "H/AppData/Roaming/aerial-pnp"),
    ],
)
def test_the_platforms_data_folder(platform, env, expected, tmp_path):
    home = tmp_path / "H"
    got = platform_data_dir(platform, env, home)
    assert got == Path(expected.replace("H/", f"{home}/"))


def test_no_old_folder_gives_the_new_one_and_creates_nothing(tmp_path, caplog):
    env = {"XDG_DATA_HOME": str(tmp_path / "data")}
    with caplog.at_level(logging.WARNING, "planner_core"):
        assert user_data_dir("linux", env, tmp_path) == tmp_path / "data" / "aerial-pnp"
    assert not (tmp_path / "data").exists() and caplog.records == []


def test_the_old_folder_is_moved_once_with_its_files(tmp_path, caplog):
    old = legacy_data_dir(tmp_path)
    (old / "scenes").mkdir(parents=True)
    (old / "scenes" / "mine.json").write_text("{}", encoding="utf-8")
    (old / "scenes" / ".autosave.json").write_text("[]", encoding="utf-8")
    env = {"XDG_DATA_HOME": str(tmp_path / "data")}
    with caplog.at_level(logging.WARNING, "planner_core"):
        new = user_data_dir("linux", env, tmp_path)
        assert (
            user_data_dir("linux", env, tmp_path) == new
        )  # the second call: nothing more to do or say
    assert new == tmp_path / "data" / "aerial-pnp" and not old.exists()
    assert (new / "scenes" / "mine.json").read_text(encoding="utf-8") == "{}"
    assert (new / "scenes" / ".autosave.json").is_file()
    assert [r.getMessage() for r in caplog.records] == [
        f"moved {old} to {new} (the platform's data folder)"
    ]


def test_when_both_exist_the_new_one_is_used_and_the_old_one_named(tmp_path, caplog):
    old = legacy_data_dir(tmp_path)
    old.mkdir()
    (old / "kept.json").write_text("{}", encoding="utf-8")
    new = tmp_path / "data" / "aerial-pnp"
    new.mkdir(parents=True)
    env = {"XDG_DATA_HOME": str(tmp_path / "data")}
    with caplog.at_level(logging.WARNING, "planner_core"):
        assert user_data_dir("linux", env, tmp_path) == new
        user_data_dir("linux", env, tmp_path)
    assert (old / "kept.json").is_file()  # left alone
    assert len(caplog.records) == 1 and str(old) in caplog.records[0].getMessage()


def test_an_old_folder_that_cannot_move_stays_in_use(tmp_path, monkeypatch, caplog):
    old = legacy_data_dir(tmp_path)
    old.mkdir()

    def cross_device(a, b):
        raise OSError(18, "Invalid cross-device link")

    monkeypatch.setattr(os, "rename", cross_device)
    with caplog.at_level(logging.WARNING, "planner_core"):
        assert user_data_dir("linux", {"XDG_DATA_HOME": str(tmp_path / "data")}, tmp_path) == old
    assert "could not be moved" in caplog.records[0].getMessage() and old.is_dir()


def test_a_symlinked_old_folder_is_not_moved(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    legacy_data_dir(tmp_path).symlink_to(target)
    env = {"XDG_DATA_HOME": str(tmp_path / "data")}
    assert user_data_dir("linux", env, tmp_path) == tmp_path / "data" / "aerial-pnp"
    assert legacy_data_dir(tmp_path).is_symlink() and target.is_dir()


def test_cache_folder_per_platform_and_the_override(tmp_path):
    from planner_core.userdirs import user_cache_dir

    home = tmp_path
    assert user_cache_dir("linux", {}, home) == home / ".cache" / "aerial-pnp"
    assert user_cache_dir("linux", {"XDG_CACHE_HOME": "/x/c"}, home) == Path("/x/c/aerial-pnp")
    assert (
        user_cache_dir("linux", {"XDG_CACHE_HOME": "rel"}, home) == home / ".cache" / "aerial-pnp"
    )
    assert user_cache_dir("darwin", {}, home) == home / "Library" / "Caches" / "aerial-pnp"
    assert user_cache_dir("win32", {"LOCALAPPDATA": "C:/L"}, home) == Path("C:/L") / "aerial-pnp"
    assert user_cache_dir("linux", {"AERIAL_PNP_CACHE": "/tmp/c"}, home) == Path("/tmp/c")
    for off in ("off", "", "0"):
        assert user_cache_dir("linux", {"AERIAL_PNP_CACHE": off}, home) is None

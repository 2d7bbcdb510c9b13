"""Waits and look-ups shared by the browser tests: a condition polled until a deadline (never a
fixed pause) and a sidebar input found by its label."""

from __future__ import annotations

import time

DEADLINE_S = 90.0
"""How long a wait may last before it fails: a deadline, not a pause (every wait returns as soon
as its condition holds). Generous: under load a software-WebGL page takes seconds per frame."""


def panel_input(page, label: str, nth: int = 0):
    """The ``nth`` input of the sidebar row labelled ``label`` (viser does not tie its labels to
    their inputs: found by the row)."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).nth(nth)


def until(cond, timeout: float = DEADLINE_S, what: str = "condition"):
    """The first truthy ``cond()``, polled every 50 ms until ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


LOCAL_SCHEMES = ("file:", "data:", "blob:")


def offline(page) -> list[str]:
    """Cut ``page`` off the network: every request but a local one (``LOCAL_SCHEMES``) is
    aborted. The list it returns fills with every URL the page asked for."""
    requests: list[str] = []

    def only_files(route) -> None:
        requests.append(route.request.url)
        if route.request.url.startswith(LOCAL_SCHEMES):
            route.continue_()
        else:
            route.abort()

    page.route("**/*", only_files)
    return requests


def went_online(requests: list[str]) -> list[str]:
    """The URLs of ``requests`` (``offline``) that were not local."""
    return [u for u in requests if not u.startswith(LOCAL_SCHEMES)]

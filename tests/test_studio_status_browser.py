"""Plan quality at a glance in a real browser (headless Debian Chromium, Playwright): the status
bar pinned at the top of the sidebar shows the drawn plan's flight time and clearance and stays in
view when every folder is open and the sidebar is scrolled to its bottom; after a typed edit the
bar's change line says the +/- against the previous plan, and the ghost of the previous plan is
drawn while its checkbox is ticked and not once it is unticked; *Pop out plots* moves the charts
into a wider window and back. One page for the module; every wait is for a condition, with a
deadline."""

from __future__ import annotations

import pytest
from page_waits import until

from studio import palette as P
from studio import status_bar
from studio.browser import barrier, open_studio
from studio.gui_sync import POPOUT_SIZE
from studio.layers import LAYERS

VIEW = (1280, 800)
DEADLINE_S = 90.0
"""How long a wait may last before it fails (each returns as soon as its condition holds)."""

BAR_JS = f"""() => {{
  const el = document.getElementById('{status_bar.BAR_ID}');
  if (el === null) return null;
  const r = el.getBoundingClientRect();
  const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
  return {{plan: el.dataset.plan, text: el.innerText, top: r.top, bottom: r.bottom,
          height: r.height, onTop: hit !== null && el.contains(hit)}};
}}"""
"""The bar as the page shows it: the plan it shows, its text, its box, and whether it is the
element seen at its centre (not covered)."""
SCROLLER_JS = f"""() => {{
  const bar = document.getElementById('{status_bar.BAR_ID}');
  const v = bar === null ? null : bar.closest('.mantine-ScrollArea-viewport');
  return v === null ? null : [v.scrollTop, v.scrollHeight, v.clientHeight, v.clientWidth];
}}"""
"""The sidebar's scroll container (the one that holds the bar): scrolled, content and view
heights, and its width [px]."""
OPEN_FOLDERS_JS = """() => {
  const closed = [...document.querySelectorAll('svg.tabler-icon-chevron-down')]
    .filter(e => getComputedStyle(e).display !== 'none' && e.getClientRects().length > 0);
  for (const icon of closed) {
    icon.parentElement.dataset.opening = '1';
    icon.dispatchEvent(new MouseEvent('click', {bubbles: true}));
  }
  return closed.length;
}"""
"""Click every closed folder's header that is shown, marked ``data-opening``; how many."""
OPENED_JS = """() => [...document.querySelectorAll('[data-opening]')].every(
  h => h.querySelector('svg.tabler-icon-chevron-down') === null)"""
"""Every folder clicked open shows it is open."""


@pytest.fixture(scope="module")
def page_client(browser, studio):
    page, client = open_studio(browser, studio, *VIEW)
    page.set_default_timeout(DEADLINE_S * 1000)
    yield page, client
    page.close()


def _bar(page, plan_counter: int) -> dict:
    """The bar once it shows plan number ``plan_counter``."""
    handle = page.wait_for_function(
        f"() => {{ const b = ({BAR_JS})(); return b !== null && b.plan === '{plan_counter}' ? b "
        f": null; }}",
        timeout=DEADLINE_S * 1000,
    )
    return handle.json_value()


def _open_every_folder(page) -> None:
    """Open every closed folder (a click event on its header; nested folders appear as their
    parents open). Setting the page up, not the behaviour tested: the events are dispatched,
    without a mouse, so that two busy cores do not spend half a minute on it."""
    for _ in range(6):
        if page.evaluate(OPEN_FOLDERS_JS) == 0:
            return
        page.wait_for_function(OPENED_JS)
    raise AssertionError("folders kept appearing closed")


def _scroll_to_bottom(page) -> list[float]:
    """Scroll the sidebar with the mouse wheel until its content's end is in view."""
    box = page.locator(f"#{status_bar.BAR_ID}").bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] / 2, VIEW[1] - 60)
    for _ in range(60):
        top, height, view, _ = page.evaluate(SCROLLER_JS)
        if top + view >= height - 2:
            return [top, height, view]
        page.mouse.wheel(0, 1500)
        page.wait_for_function(f"() => ({SCROLLER_JS})()[0] !== {top}")
    raise AssertionError("the sidebar never scrolled to its bottom")


def test_the_pinned_bar_shows_the_plan_and_stays_in_view_at_the_bottom(studio, page_client):
    page, _ = page_client
    assert studio.wait_drawn(timeout=DEADLINE_S)
    plan, counter = studio.plan, studio.plan_counter
    _open_every_folder(page)
    top, height, view = _scroll_to_bottom(page)
    assert top > 0.5 * height - view, "the sidebar was not long enough to scroll the bar away"
    bar = _bar(page, counter)
    assert 0 <= bar["top"] and bar["bottom"] <= VIEW[1] and bar["height"] > 10, bar
    assert bar["onTop"], "something covers the status bar"
    items = status_bar.bar_items(plan)
    assert f"flight {plan.duration:.1f} s" in items
    clearance = plan.verification["min_clearance_m"]
    assert f"clearance {clearance * 1e3:.0f} mm" in items
    for item in items:
        assert item in bar["text"], (item, bar["text"])
    page.evaluate(  # back to the top for the next test
        f"() => {{ document.getElementById('{status_bar.BAR_ID}')"
        f".closest('.mantine-ScrollArea-viewport').scrollTop = 0; }}"
    )


def _ghost_pixels(studio, client, helpers, shown) -> int:
    """Pixels of the ghost's colours in a render with every other layer hidden."""
    barrier(client)
    img = helpers.render(client, scale=1.0)
    mask = helpers.color_mask(img, shown["ghost_base"], 18) | helpers.color_mask(
        img, shown["ghost_ee"], 18
    )
    return int(mask.sum())


def _type_param(page, label: str, value: str) -> None:
    field = page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).first
    field.scroll_into_view_if_needed()
    field.click()
    field.press("Control+A")
    field.type(value)
    field.press("Enter")


def _checkbox(page, label: str):
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        "'mantine-Flex-root')][1]//input"
    ).first


def test_after_an_edit_the_bar_says_the_change_and_the_ghost_follows_its_toggle(
    studio, page_client, helpers
):
    page, client = page_client
    shown = helpers.calibrate(studio, client, {"ghost_base": P.GHOST_BASE, "ghost_ee": P.GHOST_EE})
    others = [s.key for s in LAYERS if s.key != "ghost" and studio.toggles[s.key]]
    for key in others:
        studio.set_toggle(key, False)
    try:
        assert studio.toggles["ghost"], "the ghost is on by default"
        assert studio.plans.previous is None
        base = _ghost_pixels(studio, client, helpers, shown)  # no ghost yet: what else matches
        before, counter = studio.plan, studio.plan_counter
        assert "vs previous: none yet" in _bar(page, counter)["text"]
        _type_param(page, "base_v_max [m/s]", "0.3")  # slower: the flight takes longer
        # each keystroke is an event ("0" is refused, "0." too): wait for the value itself
        until(lambda: studio.scene.params.get("base_v_max") == 0.3, what="the typed value")
        assert studio.wait_drawn(timeout=DEADLINE_S)
        after = studio.plan
        bar = _bar(page, studio.plan_counter)
        assert after.ok and after is not before and studio.plans.previous is before
        change = status_bar.change_words(after, before)
        assert change in bar["text"], (change, bar["text"])
        assert after.duration > before.duration and "flight +" in change
        ghost = _ghost_pixels(studio, client, helpers, shown)
        assert ghost > base + 300, f"no ghost after the edit ({ghost} px, {base} before)"
        n = studio.handled.total()
        _checkbox(page, "Previous plan (ghost)").click()
        assert studio.handled.wait_total(n, timeout=DEADLINE_S), "the click was not handled"
        assert studio.toggles["ghost"] is False
        off = _ghost_pixels(studio, client, helpers, shown)
        assert off < base + 30, f"the ghost is drawn while off ({off} px, {base} before the edit)"
    finally:
        for key in others:
            studio.set_toggle(key, True)


CHARTS_JS = """() => [...document.querySelectorAll('.uplot')].map(
  c => Math.round(c.getBoundingClientRect().width))"""
"""The width [px] of every chart on the page."""


def _charts(page, want: str) -> list[int]:
    """The charts' widths once ``want`` (a JS condition on ``w``, the widths) holds."""
    try:
        handle = page.wait_for_function(
            f"() => {{ const w = ({CHARTS_JS})(); return ({want}) ? w : null; }}",
            timeout=DEADLINE_S * 1000,
        )
    except Exception:
        raise AssertionError(f"charts {page.evaluate(CHARTS_JS)} never met {want}") from None
    return handle.json_value()


def test_the_plots_pop_out_into_a_wider_window_and_come_back(studio, page_client):
    page, _ = page_client
    _open_every_folder(page)
    sidebar = page.evaluate(SCROLLER_JS)[3]
    _charts(page, f"w.length === 6 && w.every(x => x > 100 && x < {sidebar})")
    _checkbox(page, "Pop out plots").click()
    wide = _charts(page, f"w.length === 6 && w.every(x => x > {sidebar} + 150)")
    assert min(wide) >= POPOUT_SIZE[0] - 40, wide
    _checkbox(page, "Pop out plots").click()
    _charts(page, f"w.length === 6 && w.every(x => x > 100 && x < {sidebar})")

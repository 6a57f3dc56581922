"""Drives the hub's operator console in a real headless Chromium (Debian's,
through playwright's CDP client; playwright's own browsers are never
downloaded), as an operator would at 1280x800.

Usage: console_browser.py HUB_URL OPERATOR_TOKEN SECOND_OPERATOR_TOKEN CONFLICT_ID SCREENSHOT_DIR

Signs in by keyboard, looks at every view, opens the conflict, tries a
Turtle edit that does not parse (the error must name its line), then a
second operator's tab watches while the first resolves by clicking "Take
robot's (theirs)": the second tab must show the resolution without a
reload (the `resolved` event). Every view is audited with axe-core
(through axe-playwright-python): a serious or critical violation fails.
The pictures are read back, not only seen: the plan's step boxes, role
colours and dependsOn arrows, where the scene puts each object relative
to the robot, and the success-rate bars. A screenshot of each view and
the audit's findings (axe.json) go to SCREENSHOT_DIR. The last line is "N passed, M failed"; the exit status is 1
when a check failed or the page threw.
"""

import json
import os
import sys

from axe_playwright_python.sync_playwright import Axe
from playwright.sync_api import sync_playwright

CHROMIUM = os.environ.get("FLEETKB_CHROMIUM", "/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TIMEOUT_MS = 30000

hub, token, token2, conflict, shots = sys.argv[1:6]
os.makedirs(shots, exist_ok=True)
passed = 0
failed = 0
page_errors = []
axe = Axe()
audits = {}


def check(name, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
        print("ok     " + name)
    else:
        failed += 1
        print("FAILED " + name + (": " + detail if detail else ""))


def shot(page, name):
    page.screenshot(path=os.path.join(shots, name + ".png"))


def audit(page, name):
    """axe-core over the view as it stands: serious and critical findings
    fail. The view must also fit 1280 px across (wide pictures scroll in
    their own box, the page does not)."""
    width = page.evaluate("document.documentElement.scrollWidth")
    check("the " + name + " view fits 1280 px across", width <= 1280, str(width))
    found = axe.run(page).response["violations"]
    audits[name] = [{"id": v["id"], "impact": v["impact"], "help": v["help"],
                     "nodes": [n["target"] for n in v["nodes"]]} for v in found]
    bad = [v for v in audits[name] if v["impact"] in ("serious", "critical")]
    check("the " + name + " view has no serious accessibility violation", not bad,
          "; ".join(v["id"] + " at " + json.dumps(v["nodes"][:3]) + ": " + v["help"] for v in bad))


def new_page(browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    page.on("pageerror", lambda e: page_errors.append(str(e)))
    # Refused requests (the bad edit's 400) are logged by Chromium as
    # "Failed to load resource"; they are part of the checks, not errors.
    page.on("console", lambda m: page_errors.append(m.text)
            if m.type == "error" and not m.text.startswith("Failed to load resource") else None)
    return page


def sign_in(page, tok):
    page.goto(hub + "/")
    page.wait_for_selector("#sign-in:not([hidden])")
    focused = page.evaluate("document.activeElement && document.activeElement.id")
    page.keyboard.type(tok)
    page.keyboard.press("Enter")
    page.wait_for_selector("#nav:not([hidden])")
    return focused


def visit(page, view, ready, name):
    page.click('nav a[href="#/' + view + '"]')
    try:
        page.wait_for_selector(ready)
        check("the " + name + " view shows", True)
    except Exception as e:  # noqa: BLE001 - the check reports it
        check("the " + name + " view shows", False, str(e).splitlines()[0])
    shot(page, name)
    audit(page, name)


with sync_playwright() as p:
    browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    page = new_page(browser)

    # Sign in with the keyboard alone: the token field has the focus.
    page.goto(hub + "/")
    page.wait_for_selector("#sign-in:not([hidden])")
    check("the token field is labelled", page.get_by_label("Token").count() == 1)
    shot(page, "01-sign-in")
    audit(page, "01-sign-in")
    focused = sign_in(page, token)
    check("the token field has the focus on arrival", focused == "token", str(focused))
    page.wait_for_selector("table[aria-label=Robots] tbody tr")
    robots = page.locator("table[aria-label=Robots] tbody tr").all_inner_texts()
    check("the overview lists both robots with their platforms",
          any("panda-1" in r and "panda" in r for r in robots) and any("icub-1" in r for r in robots), repr(robots))
    check("the overview says which robot is live", any("panda-1" in r and "live" in r for r in robots), repr(robots))
    check("the open conflict is counted in the navigation", page.locator("#conflict-count").inner_text().strip() == "1")
    check("the overview shows panda-1's last sync and icub-1's none",
          any("panda-1" in r and "never synced" not in r for r in robots)
          and any("icub-1" in r and "never synced" in r for r in robots), repr(robots))
    shot(page, "02-overview")
    audit(page, "02-overview")

    # The views are reached by keyboard: Tab to the history link, Enter.
    for _ in range(30):
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement.getAttribute('href')") == "#/history":
            break
    page.keyboard.press("Enter")
    try:
        page.wait_for_selector(".timeline svg")
        check("Tab and Enter open a view from the navigation", True)
    except Exception as e:  # noqa: BLE001
        check("Tab and Enter open a view from the navigation", False, str(e).splitlines()[0])

    # The token stays for the tab: a reload does not ask again.
    page.reload()
    page.wait_for_selector("#nav:not([hidden])")
    check("a reload keeps the tab signed in", page.locator("#sign-in").is_hidden())

    visit(page, "items", "#item-search", "03-items")
    page.fill("#item-search", "cup")
    check("the item search filters", page.locator("#view li").count() >= 1
          and all("cup" in t for t in page.locator("#view li").all_inner_texts()))
    page.locator("#view li a").first.click()
    page.wait_for_selector("table[aria-label='Who wrote each triple'] tbody tr")
    check("the item page credits each triple to a member", "op" in page.locator("table[aria-label='Who wrote each triple']").inner_text())
    shot(page, "04-item")
    audit(page, "04-item")

    visit(page, "history", ".timeline svg circle, .timeline svg rect.node", "05-history")
    check("the history marks the conflict", page.locator("a.tag.conflict").count() >= 1)
    page.get_by_role("button", name="Show commit").nth(1).click()
    page.wait_for_selector("#commit-detail .diff-add")
    check("a commit shows its changed triples", "10:00:05" in page.locator("#commit-detail").inner_text())
    shot(page, "05-history-commit")
    visit(page, "plans", ".timeline svg rect", "06-plan")
    # Cranfield: 1 robot, 2 human, 3 robot; 2 dependsOn 1 and 3 dependsOn 2.
    steps = page.evaluate("""() => [...document.querySelectorAll('.timeline svg > g')].map((g) => {
        const [box, band] = g.querySelectorAll('rect');
        const texts = [...g.querySelectorAll('text')].map((t) => t.textContent);
        return { head: texts[0], action: texts[1], colour: band.getAttribute('fill'), x: Number(box.getAttribute('x')) };
      })""")
    check("the plan graph draws the three steps with their performers",
          [s["head"] for s in steps] == ["1. robot", "2. human", "3. robot"], repr(steps))
    check("the robot's and the person's steps are coloured apart",
          len(steps) == 3 and steps[0]["colour"] == steps[2]["colour"] != steps[1]["colour"], repr(steps))
    check("each step names its action", len(steps) == 3 and "separator" in steps[1]["action"].lower(), repr(steps))
    check("the plan graph has one arrow per dependsOn", page.locator(".timeline svg line").count() == 2)
    check("a step is drawn right of the step it depends on",
          len(steps) == 3 and steps[0]["x"] < steps[1]["x"] < steps[2]["x"], repr(steps))
    visit(page, "scene", ".timeline svg circle", "07-scene")
    # panda-1's live graph: the cup in front of it, the table to its left, Ann looking.
    scene = page.evaluate("""() => {
        const out = {};
        for (const g of document.querySelectorAll('.timeline svg > g')) {
          const shape = g.firstElementChild, name = g.querySelector('text').textContent;
          out[name] = shape.tagName === 'circle'
            ? { kind: 'agent', x: +shape.getAttribute('cx'), y: +shape.getAttribute('cy'), fill: shape.getAttribute('fill') }
            : { kind: 'object', x: +shape.getAttribute('x') + 12, y: +shape.getAttribute('y') + 12 };
        }
        out.lines = [...document.querySelectorAll('.timeline svg line title')].map((t) => t.textContent);
        return out;
      }""")
    me, cup, table, ann = (scene.get(k) or {} for k in ("panda-1", "cup", "table", "Ann"))
    check("the scene draws the robot, the person and both objects",
          me.get("kind") == "agent" and ann.get("kind") == "agent" and cup.get("kind") == "object"
          and table.get("kind") == "object", repr(scene))
    check("the person is coloured apart from the robot", me.get("fill") != ann.get("fill"), repr(scene))
    check("the cup is drawn in front of the robot (up) and the table to its left",
          cup.get("y", 1e9) < me.get("y", 0) and table.get("x", 1e9) < me.get("x", 0), repr(scene))
    check("the scene draws who sees, reaches and looks at the cup",
          all(any(w in t and "cup" in t for t in scene["lines"]) for w in ("sees", "can reach", "looks at")),
          repr(scene["lines"]))
    visit(page, "experiences", "table[aria-label='Success rates'] tbody tr", "08-experiences")
    # Three grasps: the cup's top grasp worked; the two cans' (no grasp type) one of two.
    rates = page.locator("table[aria-label='Success rates'] tbody tr").all_inner_texts()
    rows = [r.split("\t") for r in rates]
    check("the success rates count each grasp's tries and successes",
          ["grasp", "top grasp", "1", "1", "100%"] in [[c.strip() for c in r] for r in rows]
          and any("no grasp type" in r and "50%" in r for r in rates), repr(rates))
    bars = page.evaluate("""() => [...document.querySelectorAll('.timeline svg rect')]
        .filter((r) => r.getAttribute('fill') !== '#eee').map((r) => +r.getAttribute('width'))""")
    check("each bar's length is its success rate", sorted(bars) == [200, 400], repr(bars))

    visit(page, "sparql", "#sparql-query", "09-sparql")
    page.fill("#sparql-query", "PREFIX kb: <https://w3id.org/fleetkb#>\nSELECT ?s WHERE { ?s a kb:Situation } ORDER BY ?s")
    page.click("#sparql-run")
    page.wait_for_selector("table[aria-label='Query results'] tbody tr")
    check("a query's results show as a table", page.locator("table[aria-label='Query results'] tbody tr").count() >= 1)
    page.fill("#sparql-query", "SELECT ?s WHERE {\n  ?s ?p\n")
    page.keyboard.press("Control+Enter")
    page.wait_for_selector("#sparql-out .errors")
    check("a query that does not parse shows a readable error", "failed" in page.locator("#sparql-out .errors").inner_text())
    shot(page, "10-sparql-error")

    # The conflict: open first, three sides, the differing triples marked.
    visit(page, "conflicts", "table[aria-label=Conflicts] tbody tr", "11-conflicts")
    first = page.locator("table[aria-label=Conflicts] tbody tr").first.inner_text()
    check("the open conflict is listed first", "open" in first and "Conflict " + conflict in first, first)
    check("reasons are in plain words", "https://" not in first, first)
    page.get_by_role("link", name="Conflict " + conflict).click()
    page.wait_for_selector(".three")
    sides = page.locator(".three .side")
    check("the conflict shows base, ours and theirs", sides.count() == 3)
    check("each side's changed triple is highlighted",
          page.locator(".three li.removed").count() >= 1 and page.locator(".three li.added").count() >= 2)
    check("who wrote each side is shown", "panda-1" in sides.nth(1).inner_text() and "icub-1" in sides.nth(2).inner_text())
    shot(page, "12-conflict")
    audit(page, "12-conflict")

    # A Turtle edit that does not parse: the error names the line, nothing changes.
    page.fill("#resolve-turtle", "@prefix kb: <https://w3id.org/fleetkb#> .\n<x> kb:outcome\n")
    page.click("#resolve-edit")
    page.wait_for_selector("#turtle-errors .errors")
    text = page.locator("#turtle-errors .errors").inner_text()
    check("a bad edit's error names its line", "line" in text, text)
    check("the bad edit is marked invalid", page.get_attribute("#resolve-turtle", "aria-invalid") == "true")
    shot(page, "13-conflict-bad-edit-syntax")
    audit(page, "13-conflict-bad-edit-syntax")

    # An edit that parses but breaks the item's shapes: the violation is listed.
    page.fill("#resolve-turtle", "@prefix kb: <https://w3id.org/fleetkb#> .\n"
              "<https://kb.example.org/lab/experiences/cup-grasp#attempt> a kb:Situation ; kb:skill kb:grasp .\n")
    page.click("#resolve-edit")
    page.wait_for_selector("#turtle-errors .errors li")
    text = page.locator("#turtle-errors .errors").inner_text()
    check("an edit that breaks the shapes lists the violations", "participant" in text and "outcome" in text, text)
    shot(page, "13-conflict-invalid-edit")

    # A second operator watches the same conflict in another tab.
    other = new_page(browser)
    sign_in(other, token2)
    other.goto(hub + "/#/conflict/" + conflict)
    other.wait_for_selector(".three")
    other.wait_for_selector("#live-dot.on")
    page.get_by_role("button", name="Take robot's (theirs)").click()
    page.wait_for_selector("#resolved-banner")
    check("the resolving tab shows the resolution", "theirs" in page.locator("#resolved-banner").inner_text())
    shot(page, "14-resolved")
    try:
        other.wait_for_selector("#resolved-banner", timeout=10000)
        check("the second operator sees the resolution without reloading", True)
    except Exception as e:  # noqa: BLE001
        check("the second operator sees the resolution without reloading", False, str(e).splitlines()[0])
    shot(other, "15-resolved-elsewhere")

    visit(page, "activity", "#activity li", "16-activity")
    check("the activity lists the resolution", "resolved" in page.locator("#activity").inner_text())
    browser.close()

with open(os.path.join(shots, "axe.json"), "w") as f:
    json.dump(audits, f, indent=1)
check("the page threw no error", not page_errors, "; ".join(page_errors))
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)

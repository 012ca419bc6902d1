"""A real headless browser on the page (Debian's Chromium and its chromedriver, through Selenium).

Used by the screenshot command and the page's test. ``shown_text`` reads the text the browser
renders, including inside Bokeh's shadow DOM; ``shown_values`` the header's values by name.
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path

CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
LOAD_TIMEOUT_S = 120.0     # a loaded 2-core machine renders the page in 3-25 s
VALUE_KEYS = ("t-sim", "mode", "att-error", "sigma", "speed-x", "speed-y", "speed-z", "coils", "source")

_TEXT_JS = """
const out = [];
const walk = (n) => { if (n.shadowRoot) walk(n.shadowRoot);
  for (const c of n.childNodes) { if (c.nodeType === 3) out.push(c.textContent); else walk(c); } };
walk(document.body);
return out.join('\\n');
"""
_VALUES_JS = """
const doc = window.Bokeh && Bokeh.documents && Bokeh.documents[0];
if (!doc) return null;
const out = {};
for (const k of arguments[0]) { const m = doc.get_model_by_name('value-' + k); out[k] = m ? m.text : null; }
return out;
"""


def find_browser() -> tuple[str, str] | None:
    """(chromium, chromedriver) paths, or None where either is missing."""
    browser = next((p for p in (shutil.which(n) for n in CHROMIUM) if p), None)
    driver = shutil.which("chromedriver") or (
        "/usr/bin/chromedriver" if Path("/usr/bin/chromedriver").exists() else None)
    return (browser, driver) if browser and driver else None


def open_page(url: str, width: int = 1280, height: int = 2300):
    """A headless Chromium showing ``url`` once BokehJS has rendered the document."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    found = find_browser()
    if found is None:
        raise RuntimeError("no Chromium with chromedriver found (Debian: apt-get install chromium chromium-driver)")
    browser, driver_path = found
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    driver.set_page_load_timeout(LOAD_TIMEOUT_S)
    driver.set_script_timeout(LOAD_TIMEOUT_S)
    driver.command_executor.client_config.timeout = LOAD_TIMEOUT_S + 30
    try:
        driver.get(url)
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        while shown_values(driver) is None:
            if time.monotonic() > deadline:
                raise RuntimeError(f"{url}: the page did not render within {LOAD_TIMEOUT_S:g} s")
            time.sleep(0.2)
    except BaseException:
        driver.quit()
        raise
    return driver


def shown_text(driver) -> str:
    return driver.execute_script(_TEXT_JS)


def shown_values(driver) -> dict | None:
    return driver.execute_script(_VALUES_JS, list(VALUE_KEYS))


def screenshot(driver, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(path))
    return path

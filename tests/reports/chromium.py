"""Headless Chromium for the report test: load a page offline, read back what rendered, save a screenshot.

No browser driver package is needed: a checker script is injected at the top of a copy of
the page (before any of the page's own scripts, so it sees their errors), records every
uncaught error, rejected promise and console.error/warn, and after load writes its
findings as JSON into the DOM, which ``--dump-dom`` prints. A second run takes the
screenshot. Network is off (--disable-background-networking and no proxy), and any
request the page made would show as a failed resource in the error list.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--disable-extensions", "--hide-scrollbars", "--mute-audio"]

CHECKER = """<script>(function(){var E=window.__pfErrors=[];
window.addEventListener('error',function(e){E.push('error: '+(e.message||(e.target&&(e.target.src||e.target.href))||'resource'))},true);
window.addEventListener('unhandledrejection',function(e){E.push('rejection: '+e.reason)});
['error','warn'].forEach(function(k){var f=console[k];console[k]=function(){E.push('console.'+k+': '+Array.prototype.join.call(arguments,' '));f.apply(console,arguments)}});
window.addEventListener('load',function(){setTimeout(function(){var figs=document.querySelectorAll('figure.pf-figure');var out=[];
figs.forEach(function(f,i){var img=f.querySelector('img');var plot=f.querySelector('.js-plotly-plot');
 out.push({i:i,kind:plot?'plotly':(img?'img':'none'),ok:plot?(plot.querySelectorAll('.main-svg').length>0&&plot.querySelectorAll('.scatterlayer .trace, .barlayer .trace').length>0):
  (img?(img.complete&&img.naturalWidth>0):false),traces:plot?plot.querySelectorAll('.scatterlayer .trace').length:0,w:(plot||img||f).getBoundingClientRect().width})});
var sorted=null;var t0=document.querySelector('table.sortable');if(t0&&t0.tBodies[0].rows.length>1){var heads=Array.prototype.map.call(t0.querySelectorAll('th'),function(h){return h.textContent.trim().replace(/[^a-z_0-9]/g,'')});var col=heads.indexOf('iwpei_pct');if(col<0){col=3};
 t0.querySelectorAll('th')[col].click();sorted=Array.prototype.map.call(t0.tBodies[0].rows,function(r){return r.cells[col].textContent.trim()})}
var tables=document.querySelectorAll('table.sortable').length;var wide=Array.prototype.filter.call(document.querySelectorAll('.scroll'),function(d){return d.scrollWidth>d.clientWidth}).length;
var pre=document.createElement('pre');pre.id='pf-check';pre.textContent=JSON.stringify({figures:out,errors:E,tables:tables,sorted:sorted,requests:performance.getEntriesByType('resource').map(function(e){return e.name}).filter(function(n){return !/^(data|file|blob):/.test(n)}),scrolling:wide,plotly:typeof Plotly});
document.body.appendChild(pre)},500)})})();</script>"""


def available() -> bool:
    return Path(CHROMIUM).is_file() and shutil.which(CHROMIUM) is not None


def _run(args: list[str], profile: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True, timeout=timeout)


def check_page(page: Path, work: Path, screenshot: Path | None = None, timeout: float = 90.0) -> dict:
    """Load ``page`` (a copy with the checker injected) and return the checker's findings plus Chromium's own console lines."""
    work.mkdir(parents=True, exist_ok=True)
    html = Path(page).read_text()
    probe = work / "probe.html"
    probe.write_text(re.sub(r"(<head[^>]*>)", lambda m: m.group(1) + CHECKER, html, count=1))
    proc = _run(["--enable-logging=stderr", "--v=0", "--virtual-time-budget=20000", "--window-size=1280,2000", "--dump-dom", probe.as_uri()],
                work / "profile-dom", timeout)
    m = re.search(r'<pre id="pf-check">(.*?)</pre>', proc.stdout, re.S)
    if m is None:
        raise AssertionError(f"the checker did not report (rc {proc.returncode}): {proc.stderr[-2000:]}")
    import html as _html

    found = json.loads(_html.unescape(m.group(1)))
    found["console"] = [ln for ln in proc.stderr.splitlines() if "CONSOLE" in ln]
    if screenshot is not None:
        screenshot.parent.mkdir(parents=True, exist_ok=True)
        shot = _run(["--virtual-time-budget=20000", "--window-size=1280,2400", f"--screenshot={screenshot}", Path(page).resolve().as_uri()],
                    work / "profile-shot", timeout)
        if not screenshot.is_file():
            raise AssertionError(f"no screenshot (rc {shot.returncode}): {shot.stderr[-2000:]}")
    return found

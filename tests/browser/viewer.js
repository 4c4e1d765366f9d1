// The dashboard's key figures and its link into 3-D, then the Rerun web viewer
// the daemon serves at /viewer, in headless Chromium (playwright-core, Debian's
// chromium, software rendering): the dashboard's plan with FACILITY selected
// (screenshot workbench.png), the figures' text, the "in 3-D" link; the link
// followed to the viewer, which must start, connect to the daemon's live
// recording and hold its `scan` timeline up to LAST_SCAN (the recording's
// contents are checked through the Rerun SDK in tests/viewer.rs); a screenshot
// of the viewer (viewer.png). One JSON line.
// Usage: FACILITY=F-… LAST_SCAN=N node viewer.js URL SHOTS_DIR
const { chromium } = require('playwright-core');
const path = require('path');

const T = { timeout: 60000 };

(async () => {
  const [url, shots] = process.argv.slice(2);
  const facility = process.env.FACILITY;
  const lastScan = Number(process.env.LAST_SCAN);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    // WebGL through SwiftShader: the viewer needs a GPU API, software is enough.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
           '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update',
           '--disable-sync'],
  });
  const errors = [];
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  try {
    page.on('pageerror', e => errors.push(e.message));
    const t0 = Date.now();
    await page.goto(url);
    await page.waitForSelector('#plan svg .fac', T);
    await page.click(`#facilities tr[data-facility="${facility}"]`);
    await page.waitForSelector('#viewer-link', T);
    await page.waitForFunction(() => !/^—$/.test(document.querySelector('#kpis').textContent), null, T);
    const kpis = await page.locator('#kpis').textContent();
    const link = await page.locator('#viewer-link').getAttribute('href');
    console.log('key figures: ' + kpis + ' · link ' + link);
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.waitForTimeout(300);
    await page.screenshot({ path: path.join(shots, 'workbench.png') });

    // The page sets `window._handle` to what `start()` resolves to (nothing), so
    // keep the viewer's WebHandle when the page starts it.
    await page.addInitScript(() => {
      const hook = setInterval(() => {
        try {
          const proto = wasm_bindgen.WebHandle.prototype; // the page's script's `let`
          const start = proto.start;
          proto.start = function (canvas) { window.__rerun = this; return start.call(this, canvas); };
          clearInterval(hook);
        } catch (e) { /* not there yet */ }
      }, 5);
    });
    await page.goto(new URL(link, url).href);
    const location = page.url();
    console.log('viewer at ' + location);
    await page.waitForFunction(() => window.__rerun && window.__rerun.get_active_recording_id(), null, T);
    console.log(`the viewer started (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
    const recording = await page.evaluate(() => window.__rerun.get_active_recording_id());
    // Connected: the recording's `scan` timeline reaches the last scan.
    const scanRange = () => page.evaluate(() => {
      const h = window.__rerun;
      const r = h.get_timeline_time_range(h.get_active_recording_id(), 'scan');
      const pick = (o, k, i) => o == null ? null : (o instanceof Map ? o.get(k) : (Array.isArray(o) ? o[i] : o[k]));
      return { raw: JSON.stringify(r, (_, v) => typeof v === 'bigint' ? Number(v) : (v instanceof Map ? Object.fromEntries(v) : v)),
               min: Number(pick(r, 'min', 0)), max: Number(pick(r, 'max', 1)),
               timeline: h.get_active_timeline(h.get_active_recording_id()) };
    });
    let range = await scanRange();
    console.log('scan timeline: ' + JSON.stringify(range));
    for (let k = 0; k < 120 && !(range.max >= lastScan); k++) {
      await page.waitForTimeout(500);
      range = await scanRange();
    }
    console.log('scan timeline: ' + JSON.stringify(range));
    if (!(range.max >= lastScan)) throw new Error('the viewer\'s recording does not reach scan ' + lastScan + ': ' + range.raw);
    range = [range.min, range.max];
    const panicked = await page.evaluate(() => window.__rerun.has_panicked());
    console.log(`recording ${recording}: scans ${range[0]}–${range[1]} (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
    // Let the software renderer draw a few frames of the whole scene.
    await page.waitForTimeout(Number(process.env.SETTLE_MS || 2000));
    await page.screenshot({ path: path.join(shots, 'viewer.png'), timeout: 60000 });
    console.log('DONE ' + JSON.stringify({ kpis, link, location, recording, range, panicked, errors }));
  } catch (e) {
    await page.screenshot({ path: path.join(shots, 'viewer-failed.png') }).catch(() => {});
    console.log('DONE ' + JSON.stringify({ failed: String(e), errors }));
  } finally {
    await browser.close();
  }
})();

// Drives the dashboard in headless Chromium (playwright-core, Debian's chromium):
// waits for the facility table, says READY, then waits until the page shows the
// next layout version by itself (live events), takes a screenshot and prints
// what it saw as one JSON line. Usage: node dashboard.js URL SCREENSHOT.png
const { chromium } = require('playwright-core');

(async () => {
  const [url, shot] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  try {
    const page = await browser.newPage({ viewport: { width: 1500, height: 1200 } });
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(url);
    await page.waitForSelector('#facilities tr', { timeout: 60000 });
    const first = await page.locator('#facilities tr').count();
    const before = await page.locator('#version-text').textContent();
    console.log('READY ' + JSON.stringify({ rows: first, version: before }));
    await page.waitForFunction(() => /^v2 /.test(document.querySelector('#version-text').textContent), null, { timeout: 180000 });
    await page.waitForSelector('#plan img', { timeout: 30000 });
    await page.waitForTimeout(1500);
    await page.screenshot({ path: shot, fullPage: true });
    const rows = await page.locator('#facilities tr').count();
    const version = await page.locator('#version-text').textContent();
    const plan = await page.locator('#plan img').evaluate(img => img.complete && img.naturalWidth > 0);
    console.log('DONE ' + JSON.stringify({ first, rows, version, plan, errors }));
  } finally {
    await browser.close();
  }
})().catch(e => { console.log('FAILED ' + e.message); process.exit(1); });

// Takes the README's screenshots in headless Chromium (playwright-core from
// tests/browser, Debian's chromium). Used to make docs/img/:
//   node scripts/screenshot.js dashboard URL OUT.png   the dashboard once version 2 shows
//   node scripts/screenshot.js page URL OUT.png [WAIT_MS]   any page after WAIT_MS (a viewer)
const path = require('path');
const { chromium } = require(path.join(__dirname, '../tests/browser/node_modules/playwright-core'));

(async () => {
  const [kind, url, out, waitMs] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           ...(kind === 'page' ? ['--use-gl=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'] : [])],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1500, height: 1000 } });
    await page.goto(url);
    if (kind === 'dashboard') {
      await page.waitForFunction(() => /^v2 /.test(document.querySelector('#version-text').textContent), null, { timeout: 300000 });
      await page.waitForSelector('#plan img', { timeout: 30000 });
      await page.waitForFunction(() => document.querySelector('#plan img').complete && document.querySelector('#plan img').naturalWidth > 0, null, { timeout: 30000 });
      await page.waitForTimeout(1500);
      await page.screenshot({ path: out, fullPage: false });
    } else {
      await page.waitForTimeout(Number(waitMs || 15000));
      await page.screenshot({ path: out, timeout: 180000 });
    }
  } finally {
    await browser.close();
  }
})().catch(e => { console.error(e); process.exit(1); });

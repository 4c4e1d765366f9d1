// Drives the dashboard in headless Chromium (playwright-core, Debian's chromium)
// against a daemon with tokens (issue 31): signs in as the editor (token pasted
// into the sign-in field), waits for the facility table, confirms the first
// facility, says READY, then waits until the page shows the next layout version
// by itself (live events over a fetch stream that carries the token); makes an
// edit on a stale version and reads the 412 message; takes a screenshot; signs
// out and in as the viewer, counts the edit controls (none), takes a second
// screenshot, and prints what it saw as one JSON line.
// Usage: EDITOR_TOKEN=… VIEWER_TOKEN=… node dashboard.js URL EDITOR.png VIEWER.png
const { chromium } = require('playwright-core');

async function signIn(page, token) {
  await page.fill('#token', token);
  await page.click('#signin-button');
  await page.waitForFunction(() => /^signed in as /.test(document.querySelector('#who').textContent), null, { timeout: 30000 });
  return page.locator('#who').textContent();
}

(async () => {
  const [url, editorShot, viewerShot] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  const page = await browser.newPage({ viewport: { width: 1500, height: 1200 } });
  try {
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(url);
    const editor = await signIn(page, process.env.EDITOR_TOKEN);
    await page.waitForSelector('#facilities tr', { timeout: 60000 });
    const first = await page.locator('#facilities tr').count();
    await page.locator('#facilities tr').first().locator('button', { hasText: 'confirm' }).click();
    await page.waitForFunction(() => /^v2 /.test(document.querySelector('#version-text').textContent), null, { timeout: 30000 });
    const confirmed = (await page.locator('#facilities tr').first().locator('button').first().textContent()) === 'confirmed';
    const before = await page.locator('#version-text').textContent();
    console.log('READY ' + JSON.stringify({ rows: first, version: before, editor }));
    await page.waitForFunction(() => /^v3 /.test(document.querySelector('#version-text').textContent), null, { timeout: 240000 });
    // The plan is inline SVG since issue 35: one footprint per facility.
    await page.waitForSelector('#plan svg .fac', { timeout: 30000 });
    const rows = await page.locator('#facilities tr').count();
    const version = await page.locator('#version-text').textContent();
    const plan = (await page.locator('#plan svg .fac').count()) > 0;
    // An edit made on version 1 while the layout is at 3: the daemon answers 412.
    await page.evaluate('onScreen = 1');
    await page.locator('#facilities tr').last().locator('button', { hasText: 'confirm' }).first().click();
    await page.waitForFunction(() => /layout changed/.test(document.querySelector('#message').textContent), null, { timeout: 30000 });
    const stale = await page.locator('#message').textContent();
    await page.waitForTimeout(1000);
    await page.screenshot({ path: editorShot, fullPage: true });

    await page.click('#signout');
    await page.waitForFunction(() => document.querySelector('#token').hidden === false, null, { timeout: 30000 });
    const viewer = await signIn(page, process.env.VIEWER_TOKEN);
    await page.waitForFunction(() => /^v3 /.test(document.querySelector('#version-text').textContent)
      && document.querySelectorAll('#facilities tr').length > 0, null, { timeout: 30000 });
    await page.waitForTimeout(1500);
    const viewerRows = await page.locator('#facilities tr').count();
    const viewerControls = await page.locator('#facilities button, #facilities select').count();
    await page.screenshot({ path: viewerShot, fullPage: true });
    console.log('DONE ' + JSON.stringify({ first, rows, version, plan, editor, confirmed, stale, viewer,
      viewer_rows: viewerRows, viewer_controls: viewerControls, errors }));
  } catch (e) {
    // What the page showed when a step timed out, for the test's log.
    const text = sel => page.locator(sel).first().textContent({ timeout: 1000 }).catch(() => null);
    console.log('STATE ' + JSON.stringify({ who: await text('#who'), version: await text('#version-text'),
      message: await text('#message'), rows: await page.locator('#facilities tr').count(), errors }));
    throw e;
  } finally {
    await browser.close();
  }
})().catch(e => { console.log('FAILED ' + e.message); process.exit(1); });

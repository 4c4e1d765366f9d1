// Drives the dashboard's plan view in headless Chromium (playwright-core, Debian's
// chromium) against a daemon with tokens (issue 34): signs in as the editor,
// picks the plan the test uploaded through the API (PLAN_ID), waits for the
// overlay and the list of deviations and reads them; then uploads PLAN_FILE
// through the page's upload control and reads what the newly chosen plan lists;
// takes a screenshot; prints what it saw as one JSON line.
// Usage: EDITOR_TOKEN=… PLAN_ID=… PLAN_FILE=… node plans.js URL SHOT.png
const { chromium } = require('playwright-core');

/** The rows of the deviation list: [facility, kind, off mm, turn °]. */
function rows(page) {
  return page.$$eval('#deviations tr', trs => trs.map(tr =>
    [0, 2, 3, 4].map(i => tr.children[i].textContent)));
}

/** Waits until the plan view shows plan `id`: its summary drawn for it and a loaded overlay. */
async function shown(page, id) {
  await page.waitForFunction(want => {
    const img = document.querySelector('#plan-overlay img');
    return document.querySelector('#plan-select').value === want
      && document.querySelector('#plan-summary').dataset.plan === want
      && img && img.complete && img.naturalWidth > 0;
  }, String(id), { timeout: 60000 });
  return { summary: await page.locator('#plan-summary').textContent(), rows: await rows(page) };
}

(async () => {
  const [url, shot] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  const page = await browser.newPage({ viewport: { width: 1500, height: 1400 } });
  try {
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(url);
    await page.fill('#token', process.env.EDITOR_TOKEN);
    await page.click('#signin-button');
    await page.waitForFunction(() => /^signed in as /.test(document.querySelector('#who').textContent), null, { timeout: 30000 });
    await page.waitForSelector('#facilities tr', { timeout: 60000 });
    await page.waitForFunction(id => [...document.querySelectorAll('#plan-select option')].some(o => o.value === id),
      process.env.PLAN_ID, { timeout: 30000 });
    await page.selectOption('#plan-select', process.env.PLAN_ID);
    const api = await shown(page, process.env.PLAN_ID);
    const options = await page.locator('#plan-select option').count();

    await page.setInputFiles('#plan-file', process.env.PLAN_FILE);
    await page.fill('#plan-name', 'from the page');
    await page.click('#plan-upload button');
    await page.waitForFunction(n => document.querySelectorAll('#plan-select option').length === n + 1,
      options, { timeout: 30000 });
    const chosen = await page.locator('#plan-select').inputValue();
    const form = await shown(page, chosen);
    const message = await page.locator('#plan-message').textContent();
    await page.locator('#plans').scrollIntoViewIfNeeded();
    await page.waitForTimeout(500);
    await page.screenshot({ path: shot, fullPage: true });
    console.log('DONE ' + JSON.stringify({ api, form, chosen, message, errors }));
  } catch (e) {
    const text = sel => page.locator(sel).first().textContent({ timeout: 1000 }).catch(() => null);
    console.log('STATE ' + JSON.stringify({ who: await text('#who'), summary: await text('#plan-summary'),
      message: await text('#plan-message'), rows: await page.locator('#deviations tr').count(), errors }));
    throw e;
  } finally {
    await browser.close();
  }
})().catch(e => { console.log('FAILED ' + e.message); process.exit(1); });

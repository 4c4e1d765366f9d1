// Drives the dashboard's sites (issue 32) in headless Chromium against the
// two-site daemon of tests/sites.rs. Signed in with a token of every site it
// reads the overview (one row per site) and the picker and takes a screenshot;
// clicks the second site and reads what every panel then shows (the URL's
// ?site=…, the version, the facilities, the plan), goes back and forward, reloads that link; signs in
// with a token limited to the second site (no overview, no picker: that site
// only) and opens a link to the first site (a message says why not). Prints
// what it saw as one JSON line.
// Usage: FLEET_TOKEN=… SITE_TOKEN=… node sites.js URL OVERVIEW.png SECOND.png
const { chromium } = require('playwright-core');

const WAIT = { timeout: 15000 };

async function signIn(page, token) {
  await page.fill('#token', token);
  await page.click('#signin-button');
  await page.waitForFunction(() => /^signed in as /.test(document.querySelector('#who').textContent), null, WAIT);
  return page.locator('#who').textContent();
}

/** The overview's rows as the page shows them. */
function overview(page) {
  return page.$$eval('#site-rows tr', rows => rows.map(r => {
    const cells = [...r.querySelectorAll('td')].map(td => td.textContent.trim());
    return { site: r.dataset.site, current: r.classList.contains('current'), last_scan: cells[1], received: cells[2],
      status: cells[3], layout: cells[4], facilities: Number(cells[5]), waiting: Number(cells[6]), watch: cells[7],
      changes_this_week: Number(cells[8]) };
  }));
}

/** What the site's panels show once its version `v` is on screen with its facilities. */
async function panels(page, v) {
  await page.waitForFunction(v => document.querySelector('#version-text').textContent.startsWith(v + ' ')
    && document.querySelectorAll('#facilities tr').length > 0 && document.querySelectorAll('#plan svg .fac').length > 0, v, WAIT);
  return page.evaluate(() => {
    const seen = sel => document.querySelector(sel).checkVisibility();
    const text = sel => document.querySelector(sel).textContent;
    return {
      search: location.search,
      version: text('#version-text'),
      facilities: [...document.querySelectorAll('#facilities tr')].map(r => r.dataset.facility),
      plan: [...document.querySelectorAll('#plan svg .fac')].map(p => p.dataset.facility),
      summary: text('#summary'),
      picker: seen('#site-pick') ? document.querySelector('#site-select').value : null,
      overview: seen('#sites'),
      message: seen('#site-message') ? text('#site-message') : null,
    };
  });
}

(async () => {
  const [url, overviewShot, secondShot] = process.argv.slice(2);
  const started = Date.now();
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  const page = await browser.newPage({ viewport: { width: 1400, height: 980 } });
  try {
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(url);
    const fleet = await signIn(page, process.env.FLEET_TOKEN);
    await page.waitForFunction(() => document.querySelectorAll('#site-rows tr').length >= 2, null, WAIT);
    const sites = await overview(page);
    const [first, second] = sites;
    const picker = await page.$$eval('#site-select option', o => o.map(o => o.value));
    const firstPanels = await panels(page, first.layout);
    await page.waitForTimeout(300);
    await page.screenshot({ path: overviewShot });

    // The second site: clicked in the overview, every panel reads its routes.
    await page.click(`#site-rows tr[data-site="${second.site}"]`);
    const secondPanels = await panels(page, second.layout);
    const current = (await overview(page)).filter(r => r.current).map(r => r.site);
    await page.waitForTimeout(300);
    await page.screenshot({ path: secondShot, fullPage: true });
    // The browser's back and forward buttons: the site before, then this one again.
    await page.goBack();
    const back = await panels(page, first.layout);
    await page.goForward();
    const forward = await panels(page, second.layout);
    // The link opens the same site.
    await page.goto(page.url());
    await page.waitForFunction(() => document.querySelectorAll('#site-rows tr').length >= 2, null, WAIT);
    const reloaded = await panels(page, second.layout);

    // A token of the second site only: that site, no overview, no picker.
    await page.click('#signout');
    await page.waitForFunction(() => document.querySelector('#token').hidden === false, null, WAIT);
    const limited = await signIn(page, process.env.SITE_TOKEN);
    await page.waitForFunction(() => !document.querySelector('#sites').checkVisibility(), null, WAIT);
    const limitedPanels = await panels(page, second.layout);
    // A link to the first site: refused with a message, the token's site shown.
    await page.goto(new URL('/?site=' + encodeURIComponent(first.site), url).href);
    await page.waitForFunction(() => document.querySelector('#site-message').checkVisibility(), null, WAIT);
    const refused = await panels(page, second.layout);
    console.log('DONE ' + JSON.stringify({ fleet, sites, picker, first: firstPanels, second: secondPanels, current,
      back, forward, reloaded, limited, limited_panels: limitedPanels, refused, errors, seconds: (Date.now() - started) / 1000 }));
  } catch (e) {
    const text = sel => page.locator(sel).first().textContent({ timeout: 1000 }).catch(() => null);
    console.log('STATE ' + JSON.stringify({ url: page.url(), who: await text('#who'), version: await text('#version-text'),
      message: await text('#site-message'), sites: await page.locator('#site-rows tr').count(), errors }));
    throw e;
  } finally {
    await browser.close();
  }
})().catch(e => { console.log('FAILED ' + e.message); process.exit(1); });

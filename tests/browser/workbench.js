// Drives the dashboard's workbench in headless Chromium (playwright-core, Debian's
// chromium) against a daemon with tokens (issue 35), signed in as the editor:
// hovers a facility on the interactive plan; draws REGION (two clicks) around the
// machine the first scan left out, reads the ranked candidates and accepts the
// first; re-registers the facility SPOILED (its pose spoiled by a PUT) and accepts
// the best candidate; shows a shelf's deviation map; drags the assembly table
// 0.6 m east with "keep my pose". Every step is also checked through the API here
// and in tests/workbench.rs. One screenshot per step into SHOTS_DIR; one JSON line.
// Usage: EDITOR_TOKEN=… REGION='[[x,y,z],[x,y,z]]' SPOILED=F-… node workbench.js URL SHOTS_DIR
const { chromium } = require('playwright-core');
const path = require('path');

const T = { timeout: 60000 };

(async () => {
  const [url, shots] = process.argv.slice(2);
  const token = process.env.EDITOR_TOKEN;
  const region = JSON.parse(process.env.REGION);
  const spoiled = process.env.SPOILED;
  const api = async p => (await fetch(new URL('api/v1' + p, url), { headers: { Authorization: 'Bearer ' + token } })).json();
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  const page = await browser.newPage({ viewport: { width: 1500, height: 1100 } });
  const shot = async name => {
    await page.waitForTimeout(300);
    await page.screenshot({ path: path.join(shots, `workbench-${name}.png`) });
    console.log('shot ' + name);
  };
  /** Page pixel of world point (x, y) on the plan. */
  const at = (x, y) => page.evaluate(([x, y]) => {
    const r = document.getElementById('plan-svg').getBoundingClientRect();
    return [r.left + plan.tx + plan.s * x, r.top + plan.ty - plan.s * y];
  }, [x, y]);
  const centreOf = id => page.evaluate(id => centre(footprintOf(id)), id);
  const idOf = (layout, model) => layout.placements.find(p => p.model === model).facility;
  try {
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(url);
    await page.fill('#token', token);
    await page.click('#signin-button');
    await page.waitForFunction(() => /^signed in as /.test(document.querySelector('#who').textContent), null, T);
    await page.waitForSelector('#plan svg .fac', T);
    const before = await api('/layout');

    // 1. The plan: hover shows a facility's figures.
    const agv = await centreOf(spoiled);
    await page.mouse.move(...await at(agv[0], agv[1]));
    await page.waitForSelector('#tip', { state: 'visible', timeout: 10000 });
    const tipText = await page.locator('#tip').textContent();
    console.log('tip: ' + tipText);
    await shot('plan');

    // 2. A region drawn by two clicks around the missed machine → candidates → accept the first.
    await page.click('#mode-region');
    await page.mouse.click(...await at(region[0][0], region[0][1]));
    await page.mouse.click(...await at(region[1][0], region[1][1]));
    await page.waitForSelector('#region-view:not([hidden])', T);
    await page.fill('#region-top', String(region[1][2]));
    // A wide tolerance: more models are tried, and ranked.
    await page.fill('#region-tol', '0.5');
    await page.click('#region-find');
    await page.waitForSelector('#region-result tr.cand', T);
    const ranked = await page.$$eval('#region-result tr.cand', trs => trs.map(tr => tr.dataset.model));
    console.log('candidates: ' + JSON.stringify(ranked));
    await page.hover('#region-result tr.cand >> nth=0');
    await shot('region');
    await page.click('#region-result tr.cand >> nth=0 >> button.accept');
    await page.waitForFunction(() => /added as v/.test(document.querySelector('#bench-message').textContent), null, T);
    const added = await api('/layout');
    const tableId = idOf(added, ranked[0]);
    await page.waitForSelector(`#plan .fac[data-facility="${tableId}"]`, T);
    const tableRow = await page.locator(`#facilities tr[data-facility="${tableId}"]`).count() === 1;
    const tableOnPlan = await page.locator(`#plan .fac[data-facility="${tableId}"]`).count() === 1;
    console.log('added ' + tableId + ': ' + await page.locator('#bench-message').textContent());
    await shot('added');

    // 3. The spoiled facility re-registered on demand; the best candidate accepted.
    await page.click(`#facilities tr[data-facility="${spoiled}"] td >> nth=0`);
    await page.waitForSelector('#register-go', T);
    await page.click('#register-go');
    await page.waitForSelector('#register-result tr.cand', T);
    const best = await page.locator('#register-result tr.cand >> nth=0').getAttribute('data-model');
    await page.hover('#register-result tr.cand >> nth=0');
    await shot('register');
    await page.click('#register-result tr.cand >> nth=0 >> button.accept');
    await page.waitForFunction(() => /accepted from the re-registration/.test(document.querySelector('#bench-message').textContent), null, T);
    const back = (await api('/layout')).placements.find(p => p.facility === spoiled);

    // 4. A shelf's deviation map in the facility view.
    const shelf = idOf(added, 'ShelfD_01');
    await page.click(`#facilities tr[data-facility="${shelf}"] td >> nth=0`);
    await page.waitForSelector('#heat svg rect.cell', T);
    const heat = await page.locator('#heat-figures').textContent();
    console.log('deviation: ' + heat);
    await shot('deviation');

    // 5. A facility dragged 0.6 m east, its pose kept as let go.
    const table = idOf(added, 'assembly_table');
    await page.click(`#facilities tr[data-facility="${table}"] td >> nth=0`);
    await page.check('#keep-pose');
    const c = await centreOf(table);
    const [x0, y0] = await at(c[0], c[1]);
    const [x1] = await at(c[0] + 0.6, c[1]);
    await page.mouse.move(x0, y0);
    await page.mouse.down();
    for (let k = 1; k <= 8; k++) await page.mouse.move(x0 + (x1 - x0) * k / 8, y0);
    await page.mouse.up();
    await page.waitForFunction(() => /kept at/.test(document.querySelector('#bench-message').textContent), null, T);
    await page.waitForFunction(id => document.querySelector('#changes li') && document.querySelector('#changes li').textContent.includes(id), table, T);
    const dragged = await page.locator('#changes li >> nth=0').textContent();
    console.log('dragged: ' + dragged);
    await page.mouse.move(5, 5);
    await page.waitForSelector('#heat svg rect.cell', T);
    await shot('drag');
    const changes = await api('/changes');
    const last = changes[changes.length - 1];
    console.log('DONE ' + JSON.stringify({
      tip: tipText, first: ranked[0], ranked, table_row: tableRow, table_on_plan: tableOnPlan,
      best, back: back.world_from_model, heat, dragged, last, errors,
    }));
  } catch (e) {
    await page.screenshot({ path: path.join(shots, 'workbench-failed.png') }).catch(() => {});
    console.log('DONE ' + JSON.stringify({ errors: errors.concat([String(e)]) }));
  } finally {
    await browser.close();
  }
})();

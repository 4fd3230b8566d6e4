// Drives the system Chromium (Debian's package, through playwright-core) over the page written by
// `ease-gltf batch --report-html`, offline, and prints what it saw as one JSON line; tests/preview.rs
// compares that with the run. Usage: node report.mjs REPORT.html SCREENSHOT.png
// Every wait is bounded by the page reaching a state; the timeouts only keep a broken page from
// hanging the test.
import { open } from './browser.mjs';
import { fileURLToPath } from 'node:url';
import { existsSync } from 'node:fs';

const [page, shot] = process.argv.slice(2);
const { browser, page: p, url, requests, errors } = await open(page, { width: 1600, height: 700 });
await p.waitForFunction(() => window.report, null, { timeout: 60000 });
const table = () => p.$$eval('#files tbody tr', (trs) => trs.map((tr) => {
  const cells = [...tr.children].map((td) => td.textContent);
  const a = tr.querySelector('a.preview');
  return { file: cells[0], status: cells[1], error: cells[2], subsequences: cells[3], requested: cells[4], measured: cells[5], seconds: cells[8], link: a ? a.href : null };
}));
const out = { rows: await table() };
out.summary = await p.$eval('#summary', (e) => e.textContent);
out.times = await p.$$eval('#times', (es) => es.map((e) => e.textContent));
for (const r of out.rows) r.exists = r.link ? existsSync(fileURLToPath(r.link)) : null;
await p.screenshot({ path: shot, fullPage: true });
// filter by status, then by text; sort by file, descending (the table starts ascending by file:
// one click on its header reverses it)
await p.selectOption('#status', 'failed');
out.failed = await table();
await p.selectOption('#status', 'all');
await p.fill('#filter', 'two_anim');
out.filtered = await table();
await p.fill('#filter', '');
await p.click('#files th:first-child');
out.descending = (await table()).map((r) => r.file);
// a preview link opens a working preview page
const first = out.rows.find((r) => r.link);
if (first) {
  await p.goto(first.link);
  await p.waitForFunction(() => window.preview && (window.preview.state.ready || window.preview.state.errors.length), null, { timeout: 120000 });
  out.previewReady = await p.evaluate(() => window.preview.state.ready);
}
out.requests = requests.filter((r) => r !== url && !(first && r === first.link));
out.errors = errors;
console.log(JSON.stringify(out));
await browser.close();

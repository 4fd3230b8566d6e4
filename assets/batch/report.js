// ease-gltf batch report: one row per file of the run, sortable (click a header) and filterable
// (text over file and error, a status menu); the data is the JSON in the page. `window.report`
// is the hook the browser test reads the table through.
'use strict';

const DATA = JSON.parse(document.getElementById('data').textContent);
const app = document.getElementById('app');
const el = (tag, attrs, parent) => {
  const e = Object.assign(document.createElement(tag), attrs || {});
  if (parent) parent.appendChild(e);
  return e;
};
const fmt = (x) => (x === null || x === undefined ? '' : (x >= 0 ? '+' : '') + x.toFixed(3));
// min / median / max: a few short or nearly still subsequences pull a mean away from what most
// subsequences of a file have (the median of a report without one: its mean)
const middle = (s) => (s.median === undefined ? s.mean : s.median);
const stats = (s) => (s ? `${fmt(s.min)} / ${fmt(middle(s))} / ${fmt(s.max)}` : '');
const median = (xs) => {
  const v = [...xs].sort((a, b) => a - b), n = v.length;
  return n % 2 ? v[(n - 1) / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
};
const secs = (x) => (x === null || x === undefined ? '' : x < 10 ? x.toPrecision(3) : x.toFixed(1));

const bar = el('div', { id: 'bar' }, app);
el('span', { textContent: 'filter' }, bar);
const text = el('input', { id: 'filter', type: 'search', placeholder: 'file or error' }, bar);
el('span', { textContent: 'status' }, bar);
const status = el('select', { id: 'status' }, bar);
for (const s of ['all', ...new Set(DATA.rows.map((r) => r.status))]) el('option', { value: s, textContent: s }, status);
const count = el('span', { id: 'count' }, bar);
el('div', { id: 'summary', textContent: DATA.summary }, app);
// time per eased file: skewed (a few large files take most of a run), so its median and its largest
const eased = DATA.rows.filter((r) => r.status === 'eased');
if (eased.length) {
  const slowest = eased.reduce((a, b) => (b.seconds > a.seconds ? b : a));
  el('div', { id: 'times', textContent: `time per eased file: median ${secs(median(eased.map((r) => r.seconds)))} s, largest ${secs(slowest.seconds)} s (${slowest.file})` }, app);
}

// column: header, value for sorting, cell text (or element), class
const columns = [
  ['file', (r) => r.file, (r) => r.file],
  ['status', (r) => r.status, (r) => r.status, 'status'],
  ['error', (r) => r.error || '', (r) => r.error || '', 'error'],
  ['subsequences', (r) => r.subsequences, (r) => String(r.subsequences), 'num'],
  ['Δ requested min / median / max', (r) => (r.delta && r.delta.requested ? middle(r.delta.requested) : -Infinity), (r) => stats(r.delta && r.delta.requested), 'num'],
  ['Δ measured min / median / max', (r) => (r.delta && r.delta.measured ? middle(r.delta.measured) : -Infinity), (r) => stats(r.delta && r.delta.measured), 'num'],
  ['measured − requested max', (r) => (r.delta && r.delta.error ? Math.max(Math.abs(r.delta.error.min), Math.abs(r.delta.error.max)) : -Infinity), (r) => (r.delta && r.delta.error ? Math.max(Math.abs(r.delta.error.min), Math.abs(r.delta.error.max)).toFixed(3) : ''), 'num'],
  ['categories', (r) => categories(r), (r) => categories(r)],
  ['seconds', (r) => r.seconds, (r) => secs(r.seconds), 'num'],
  ['preview', (r) => r.preview || '', (r) => (r.preview ? el('a', { href: r.preview, textContent: 'preview', className: 'preview' }) : r.preview_error || '')],
];

function categories(r) {
  if (!r.delta) return '';
  return Object.entries(r.delta.categories).map(([k, v]) => `${k} ${v}`).join(', ');
}

const table = el('table', { id: 'files' }, app);
const head = el('tr', {}, el('thead', {}, table));
const body = el('tbody', {}, table);
const sort = { column: 0, dir: 1 };
columns.forEach(([name], i) => {
  const th = el('th', { textContent: name }, head);
  th.onclick = () => {
    sort.dir = sort.column === i ? -sort.dir : 1;
    sort.column = i;
    draw();
  };
});

function visibleRows() {
  const q = text.value.toLowerCase(), st = status.value;
  const rows = DATA.rows.filter((r) => (st === 'all' || r.status === st) && (!q || (r.file + ' ' + (r.error || '')).toLowerCase().includes(q)));
  const key = columns[sort.column][1];
  return rows.sort((a, b) => {
    const x = key(a), y = key(b);
    return (x < y ? -1 : x > y ? 1 : 0) * sort.dir;
  });
}

function draw() {
  body.innerHTML = '';
  head.querySelectorAll('th').forEach((th, i) => { th.className = i === sort.column ? (sort.dir > 0 ? 'asc' : 'desc') : ''; });
  const rows = visibleRows();
  for (const r of rows) {
    const tr = el('tr', { className: r.status }, body);
    for (const [, , cell, cls] of columns) {
      const td = el('td', { className: cls || '' }, tr);
      const v = cell(r);
      if (typeof v === 'string') td.textContent = v;
      else td.appendChild(v);
    }
  }
  count.textContent = `${rows.length} of ${DATA.rows.length} files`;
}

text.oninput = draw;
status.onchange = draw;
draw();

window.report = { data: DATA, sort, draw };

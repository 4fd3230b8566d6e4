// Drives the system Chromium (Debian's package, through playwright-core) over one page written
// by `ease-gltf preview`, offline, and prints what it saw as one JSON line; tests/preview.rs
// compares that with the files (and the picking renders with the files' positions). Usage: node check.mjs PAGE.html SCREENSHOT.png FRAME...
// EASE_GLTF_PREVIEW_SELECT=ANIM:NODE first picks an animation and a node in the menus.
//
// Every wait below is bounded by the page reaching a state (ready, a frame advanced), never by
// elapsed time; the timeouts only keep a broken page from hanging the test.
import { open } from './browser.mjs';
import { writeFileSync } from 'node:fs';

const [page, shot, ...frameArgs] = process.argv.slice(2);
const { browser, page: p, url, requests, errors } = await open(page, { width: 1320, height: 860 });
await p.waitForFunction(() => window.preview && (window.preview.state.ready || window.preview.state.errors.length), null, { timeout: 120000 });
const select = process.env.EASE_GLTF_PREVIEW_SELECT;
if (select && (await p.evaluate(() => window.preview.state.ready))) {
  const [anim, node] = select.split(':');
  await p.selectOption('#anim', anim);
  await p.selectOption('#node', node);
}
const info = await p.evaluate(() => ({ ...window.preview.state }));
// the line saying what the viewer cannot show: its text, and whether it is drawn
const problem = await p.evaluate(() => {
  const e = document.getElementById('problem');
  return { text: e.textContent, visible: e.offsetHeight > 0 };
});
const out = { url, info, problem, readings: [], steps: [], play: null };

const read = () => p.evaluate(() => {
  const v = window.preview, n = v.state.node;
  return {
    frame: v.state.frame,
    scrub: Number(document.getElementById('scrub').value),
    times: v.actionTimes(),
    local: [v.nodePosition(0, n), v.nodePosition(1, n)],
    world: [v.nodeWorld(0, n), v.nodeWorld(1, n)],
    pixel: [v.nodePixel(0, n), v.nodePixel(1, n)],
  };
});

// a page without an analyzed node (nothing to read back) stops at loading
if (info.ready && info.node !== null) {
  // the scrubber: set its value as a user drags it, then read the scene
  for (const k of frameArgs.map(Number)) {
    await p.$eval('#scrub', (e, k) => { e.value = k; e.dispatchEvent(new Event('input')); }, k);
    out.readings.push({ asked: k, ...(await read()) });
  }
  // frame stepping: the buttons, then the arrow keys
  await p.click('#next');
  out.steps.push(await read());
  await p.click('#prev');
  out.steps.push(await read());
  await p.keyboard.press('ArrowRight');
  out.steps.push(await read());
  // play from frame 0 until the clock has moved 3 frames, then pause
  await p.$eval('#scrub', (e) => { e.value = 0; e.dispatchEvent(new Event('input')); });
  const before = await read();
  await p.click('#play');
  await p.waitForFunction(() => window.preview.state.frame >= 3, null, { timeout: 60000 });
  await p.click('#play');
  out.play = { before, after: await read(), playing: await p.evaluate(() => window.preview.state.playing) };
  // the screenshot: the middle frame
  const mid = Math.floor((info.frames - 1) / 2);
  await p.$eval('#scrub', (e, k) => { e.value = k; e.dispatchEvent(new Event('input')); }, mid);
  await p.screenshot({ path: shot, fullPage: true });
  out.ghosts = await p.evaluate(() => [window.preview.ghosts(0), window.preview.ghosts(1)]);
  // the picking renders at the last frame asked: only the chosen node, flat magenta, one PNG per
  // side beside the screenshot (SHOT.pick0.png, SHOT.pick1.png), and the cameras that drew them
  const k = Number(frameArgs[frameArgs.length - 1]);
  await p.$eval('#scrub', (e, k) => { e.value = k; e.dispatchEvent(new Event('input')); }, k);
  out.pick = { frame: await p.evaluate(() => window.preview.state.frame), sides: [] };
  for (const side of [0, 1]) {
    const r = await p.evaluate((i) => window.preview.pick(i, window.preview.state.node), side);
    const file = shot.replace(/\.png$/, '') + `.pick${side}.png`;
    writeFileSync(file, Buffer.from(r.png.split(',')[1], 'base64'));
    delete r.png;
    out.pick.sides.push({ file, ...r });
  }
}
out.requests = requests.filter((r) => r !== url);
out.errors = errors;
console.log(JSON.stringify(out));
await browser.close();

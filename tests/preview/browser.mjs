// The one way the preview tests open a page: Debian's Chromium through playwright-core, WebGL
// in software (SwiftShader: no GPU here), offline, every request and console error recorded.
import { chromium } from 'playwright-core';
import { pathToFileURL } from 'node:url';

/** Opens `file` (a path) at `viewport`; returns { browser, page, url, requests, errors }. */
export async function open(file, viewport) {
  const browser = await chromium.launch({
    executablePath: process.env.EASE_GLTF_CHROMIUM || '/usr/bin/chromium',
    args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
  const context = await browser.newContext({ offline: true, viewport });
  const url = pathToFileURL(file).href;
  const requests = [];
  const errors = [];
  context.on('request', (r) => requests.push(r.url()));
  const page = await context.newPage();
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  return { browser, page, url, requests, errors };
}

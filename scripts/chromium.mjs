// Headless Chromium as the tests, the benchmark and the screenshots launch it: Debian's (installed by
// scripts/setup-browser.sh; never a downloaded one), driven by playwright-core, WebGL by SwiftShader.
import { chromium } from 'playwright-core';

/** The flags every headless run uses (docs/toolchain.md). */
export const CHROMIUM_ARGS = [
  '--no-sandbox',
  '--disable-gpu',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader',
];

/** Launches it (`CHROMIUM` overrides the executable). */
export function launchChromium() {
  return chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', args: CHROMIUM_ARGS });
}

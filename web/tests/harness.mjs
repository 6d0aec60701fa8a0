// What the browser tests of web/tests share: their environment (set by
// tests/web/run_in_chromium.sh), checks that print and collect failures, a bounded poll, and
// child processes started in the source folder with their stderr kept.
import { spawn } from 'node:child_process';

// The environment variable `name` (the test fails without it).
export const env = (name) => {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (run through tests/web/run_in_chromium.sh)`);
  return v;
};

// The checks that failed so far.
export const failures = [];
// Prints one check and keeps it when it failed.
export const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};
export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
// Polls `probe` until it returns a truthy value (or `timeoutMs` passes: then the last value).
export async function eventually(probe, timeoutMs = 20000, everyMs = 100) {
  const end = Date.now() + timeoutMs;
  let v;
  while (Date.now() < end) {
    try {
      v = await probe();
      if (v) return v;
    } catch {
      v = undefined;
    }
    await sleep(everyMs);
  }
  return v;
}

// The processes start() started (the test kills them at the end).
export const children = [];
// Starts `exe args` in `cwd`, keeping its stderr in `.err`.
export function start(exe, args, cwd) {
  const child = spawn(exe, args, { cwd, stdio: ['ignore', 'pipe', 'pipe'] });
  child.err = '';
  child.stderr.on('data', (d) => (child.err += d.toString()));
  child.stdout.on('data', () => {});
  children.push(child);
  return child;
}

// Ends every child: SIGTERM, then SIGKILL for those still there after `graceMs`.
export async function stopChildren(graceMs) {
  for (const c of children) if (c.exitCode === null) c.kill('SIGTERM');
  await sleep(graceMs);
  for (const c of children) if (c.exitCode === null) c.kill('SIGKILL');
}

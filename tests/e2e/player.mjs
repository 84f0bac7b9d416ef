// The stimulus where experiments show it: the embeddable player framed by a page of another origin,
// speaking Player.js, and the example jsPsych experiment.
import { OUT, assert, check, newPage } from './harness.mjs';

export const name = 'player';

/** Runs this journey's checks, each in a page of its own (`t`: the run's browser, site, errors and
 * JawMoCap's stimulus link). */
export async function run(t) {
  const { url } = t;
  await check(
    'the embeddable player, framed by a page of another origin, speaks Player.js: ready, getDuration, play to ended',
    async () => {
      const link = await t.link();
      assert(link.includes('#s='), `not a stimulus link: ${link.slice(0, 60)}`);
      const embedUrl = `${url}embed.html${link.slice(link.indexOf('#'))}`;
      // the parent: another origin (another port), a few lines of the Player.js player side
      const parentHtml = `<!doctype html><body><iframe id="f" src="${embedUrl}" width="320" height="240"></iframe><script>
      window.log = [];
      const f = document.getElementById('f');
      const call = (method, value, listener) => f.contentWindow.postMessage(JSON.stringify({ context: 'player.js', method, value, listener }), '*');
      window.addEventListener('message', (e) => { try { window.log.push(JSON.parse(e.data)); } catch { window.log.push({ bad: String(e.data) }); } });
      f.addEventListener('load', () => { for (const ev of ['ready', 'play', 'ended']) call('addEventListener', ev, ev); });
      window.call = call;
    </script></body>`;
      const { createServer } = await import('node:http');
      const other = createServer((req, res) => res.writeHead(200, { 'content-type': 'text/html' }).end(parentHtml));
      await new Promise((r) => other.listen(0, '127.0.0.1', r));
      try {
        const { context: ctx, page: pp } = await newPage(t, 'embed parent');
        await pp.goto(`http://localhost:${other.address().port}/`);
        const events = (name) => pp.evaluate((n) => window.log.filter((m) => m.event === n), name);
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ready'), null, { timeout: 30000 });
        const ready = (await events('ready'))[0];
        assert(ready.context === 'player.js' && ready.value.methods.includes('getDuration'), JSON.stringify(ready));
        // malformed calls are ignored: no answer, no error
        await pp.evaluate(() => {
          window.call('getDuration', undefined, 7);
          window.call('nope');
          window.call('setCurrentTime', 'x');
        });
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getDuration'), null, { timeout: 5000 });
        const d = (await events('getDuration'))[0];
        assert(
          Math.abs(d.value - 5) < 1e-9 && d.listener === 7,
          `getDuration answered ${JSON.stringify(d)} (the stimulus is 300 frames at 60 Hz)`,
        );
        await pp.evaluate(() => window.call('play'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'ended'), null, { timeout: 60000 });
        assert((await events('play')).length === 1, 'one play event');
        await pp.evaluate(() => window.call('getCurrentTime', undefined, 't'));
        await pp.waitForFunction(() => window.log.some((m) => m.event === 'getCurrentTime'), null, { timeout: 5000 });
        const now = (await events('getCurrentTime'))[0];
        assert(now.value > 4.9, `at the end the time is ${now.value} s`);
        const frame = pp.frames().find((f) => f.url().includes('embed.html'));
        const shown = await frame.evaluate(() => [
          document.body.dataset.playerReady,
          document.body.dataset.playerEnded,
        ]);
        assert(shown[0] === '300' && shown[1] === '1', `embed dataset ${shown}`);
        console.log(
          `    embedded player: ready with ${shown[0]} frames, getDuration ${d.value} s, played to ended (time ${now.value.toFixed(3)} s)`,
        );
        await ctx.close();
      } finally {
        other.close();
      }
    },
  );

  await check(
    'the example jsPsych experiment runs its three trials (amplitude 1 / 0.5, audio ±100 ms) to the data table',
    async () => {
      const { context: ctx, page: pe } = await newPage(t, 'experiment');
      await pe.goto(`${url}example-experiment.html`);
      // answer F in the first trial once its face is playing
      await pe.waitForFunction(() => !!document.querySelector('iframe'), null, { timeout: 30000 });
      const player = await (await pe.waitForSelector('iframe')).contentFrame();
      await player.waitForFunction(() => Number(document.body.dataset.playerFrame ?? 0) > 10, null, { timeout: 30000 });
      await pe.keyboard.press('f');
      await pe.waitForFunction(() => document.body.dataset.experimentDone === '3', null, { timeout: 90000 });
      const rows = await pe.$$eval('#experiment-data tbody tr', (trs) =>
        trs.map((tr) => Array.from(tr.children).map((td) => td.textContent)),
      );
      const head = await pe.$$eval('#experiment-data thead th', (th) => th.map((x) => x.textContent));
      const col = (r, name) => r[head.indexOf(name)];
      assert(rows.length === 3, `${rows.length} rows`);
      assert(
        rows.map((r) => col(r, 'amplitude')).join() === '1,0.5,1' &&
          rows.map((r) => col(r, 'audio_offset_ms')).join() === '0,100,-100',
        JSON.stringify(rows),
      );
      assert(
        rows.every((r) => col(r, 'ended') === 'true' && Math.abs(Number(col(r, 'duration_s')) - 1.5) < 1e-9),
        JSON.stringify(rows),
      );
      assert(
        col(rows[0], 'response') === 'f' && Number(col(rows[0], 'rt')) > 0,
        `first trial: response ${col(rows[0], 'response')}, rt ${col(rows[0], 'rt')}`,
      );
      console.log(
        `    example experiment: 3 trials; trial 1 answered F at ${col(rows[0], 'rt')} ms after its first frame; audio played: ${rows.map((r) => col(r, 'audio_played')).join(', ')}`,
      );
      await pe.screenshot({ path: new URL('example-experiment.png', OUT).pathname });
      await ctx.close();
    },
  );
}

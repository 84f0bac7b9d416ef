// One slider per control (command M̄, 0–1) plus the jaw; shows the filtered activity under each.

export interface MusclePanel {
  values(): { commands: number[]; jawDeg: number };
  set(commands: number[], jawDeg: number): void;
  showActivity(activations: Float64Array): void;
}

const TITLES: Record<string, string> = {
  LLS: 'levator labii superioris: raises the upper lip',
  'LAO+ZYG': 'levator anguli oris + zygomaticus major (one command): raise and widen the corners',
  DAO: 'depressor anguli oris: lowers the corners',
  DLI: 'depressor labii inferioris: lowers the lower lip',
  MENT: 'mentalis: raises the chin and the lower lip',
  OOS: 'orbicularis oris superior: purses the upper lip',
  OOI: 'orbicularis oris inferior: purses the lower lip',
  FROmed: 'frontalis, medial belly: raises the inner brows',
  FROlat: 'frontalis, lateral belly: raises the brows',
  'CORR+PROC': 'corrugator supercilii + procerus (one command): the frown, brows down and together',
  OOCo: 'orbicularis oculi, orbital part: squints, lowers the brows',
  OOCp: 'orbicularis oculi, palpebral part: closes the eyelids (a blink)',
  LPS: 'levator palpebrae superioris: raises the upper eyelids',
  NAS: 'nasalis: draws the nose wings down and in',
  LLSAN: 'levator labii superioris alaeque nasi: raises the nose wings (the sneer)',
  ZYGmin: 'zygomaticus minor: raises the cheeks',
  RIS: 'risorius: pulls the mouth corners straight out',
  BUC: 'buccinator: pulls the corners back, presses the cheeks in',
  PLAT: 'platysma: draws the corners and the lower lip down and out',
  INC: 'incisivus: draws the corners in (the pucker)',
};

/** The upper face's controls (shown first, under their own heading). */
const UPPER_NAMES = new Set(['FROmed', 'FROlat', 'CORR+PROC', 'OOCo', 'OOCp', 'LPS', 'NAS', 'LLSAN']);
/** A control's muscle name without the side of the bilateral set (`LLS_R` → `LLS`). */
const base = (n: string) => n.replace(/_[RL]$/, '');
const UPPER = { has: (n: string) => UPPER_NAMES.has(base(n)) };
const title = (n: string) => {
  const t = TITLES[base(n)] ?? n;
  return n.endsWith('_R') ? `${t} (the talker's right side)` : n.endsWith('_L') ? `${t} (the talker's left side)` : t;
};

export function createMusclePanel(
  host: HTMLElement,
  controlNames: string[],
  jawMaxDeg: number,
  onChange: () => void,
): MusclePanel {
  host.replaceChildren();
  const inputs: HTMLInputElement[] = [];
  const outputs: HTMLOutputElement[] = [];
  const bars: HTMLSpanElement[] = [];
  const row = (label: string, title: string, min: number, max: number, step: number, id: string) => {
    const div = document.createElement('div');
    div.className = 'slider';
    const l = document.createElement('label');
    l.textContent = label;
    l.title = title;
    l.htmlFor = id;
    const input = document.createElement('input');
    input.type = 'range';
    input.id = id;
    input.min = String(min);
    input.max = String(max);
    input.step = String(step);
    input.value = '0';
    input.title = title;
    const out = document.createElement('output');
    out.htmlFor.add(id);
    out.textContent = '0';
    input.addEventListener('input', () => {
      out.textContent = Number(input.value).toFixed(2);
      onChange();
    });
    div.append(l, input, out);
    const bar = document.createElement('div');
    bar.className = 'bar';
    const fillBar = document.createElement('span');
    bar.append(fillBar);
    div.append(document.createElement('span'), bar);
    host.append(div);
    return { input, out, fillBar };
  };
  const grouped = controlNames.some((n) => UPPER.has(n));
  const heading = (t: string) => {
    const h = document.createElement('h4');
    h.className = 'group';
    h.textContent = t;
    host.append(h);
  };
  // sliders keep their control index in their id (ctl-0 … ctl-N), whatever the order they are shown in
  const order = controlNames.map((_, k) => k);
  if (grouped) order.sort((a, b) => Number(!UPPER.has(controlNames[a])) - Number(!UPPER.has(controlNames[b])) || a - b);
  order.forEach((k, i) => {
    const name = controlNames[k];
    if (grouped && i === 0) heading('upper face');
    if (grouped && !UPPER.has(name) && (i === 0 || UPPER.has(controlNames[order[i - 1]]))) heading('lower face');
    const r = row(name, title(name), 0, 1, 0.01, `ctl-${k}`);
    inputs[k] = r.input;
    outputs[k] = r.out;
    bars[k] = r.fillBar;
  });
  const jaw = row('jaw (°)', 'jaw opening about the condylar hinge, degrees', 0, jawMaxDeg, 0.1, 'ctl-jaw');
  return {
    values: () => ({ commands: inputs.map((i) => Number(i.value)), jawDeg: Number(jaw.input.value) }),
    set(commands, jawDeg) {
      commands.forEach((c, k) => {
        inputs[k].value = String(c);
        outputs[k].textContent = c.toFixed(2);
      });
      jaw.input.value = String(jawDeg);
      jaw.out.textContent = jawDeg.toFixed(1);
    },
    showActivity(a) {
      for (let k = 0; k < bars.length; k++) bars[k].style.width = `${Math.max(0, Math.min(1, a[k])) * 100}%`;
    },
  };
}

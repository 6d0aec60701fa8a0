// Streaming line charts on uPlot: a chart keeps its columns and redraws at most once per
// animation frame, however fast points come in.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

// Series colours (Okabe-Ito), in order.
const palette = ['#0072B2', '#E69F00', '#009E73', '#CC79A7', '#D55E00', '#56B4E9'];

// A vertical axis's size (px) that fits its longest tick value: uPlot's fixed 50 px put
// "10,000" over the axis title. uPlot calls it again until the size settles.
export function fitTickValues(self, values, axisIdx, cycleNum) {
  const axis = self.axes[axisIdx];
  if (cycleNum > 1) return axis._size;
  let longest = '';
  for (const v of values || []) if (v !== null && String(v).length > longest.length) longest = String(v);
  let size = axis.ticks.size + axis.gap;
  if (longest) {
    self.ctx.font = axis.font[0];
    size += self.ctx.measureText(longest).width / (window.devicePixelRatio || 1);
  }
  return Math.max(30, Math.ceil(size) + 4);
}

export class StreamChart {
  // `series`: [{label, scale: 'y' | 'r'}]; x is `xLabel`; `maxPoints` bounds the columns.
  constructor(el, xLabel, series, { maxPoints = 5000, rightLabel = '', height = 160 } = {}) {
    this.el = el;
    this.maxPoints = maxPoints;
    this.data = [[], ...series.map(() => [])];
    this.pending = false;
    const width = () => Math.max(200, el.clientWidth || 300);
    const axes = [{ label: xLabel }, { scale: 'y', size: fitTickValues }];
    if (series.some((s) => s.scale === 'r')) {
      axes.push({ scale: 'r', side: 1, label: rightLabel, size: fitTickValues, grid: { show: false } });
    }
    this.plot = new uPlot(
      {
        width: width(),
        height,
        scales: { x: { time: false } },
        axes,
        series: [{ label: xLabel }, ...series.map((s, i) => ({ label: s.label, scale: s.scale || 'y', stroke: palette[i % palette.length], width: 1.5 }))],
        legend: { live: false },
      },
      this.data,
      el,
    );
    new ResizeObserver(() => this.plot.setSize({ width: width(), height })).observe(el);
  }

  // Appends one point (x, then a value per series).
  push(x, values) {
    this.data[0].push(x);
    values.forEach((v, i) => this.data[i + 1].push(v));
    if (this.data[0].length > this.maxPoints) for (const col of this.data) col.shift();
    this.schedule();
  }

  // Replaces every point: rows of [x, values...].
  set(rows) {
    this.data = this.data.map((_, i) => rows.map((r) => r[i]));
    this.schedule();
  }

  clear() {
    this.set([]);
  }

  points() {
    return this.data[0].length;
  }

  schedule() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.plot.setData(this.data);
    });
  }
}

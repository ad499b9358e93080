// Draws JPEG frames on a canvas as they come, without piling up: while one frame decodes, only
// the newest waiting frame is kept (latest wins), and drawing happens once per animation frame.

export class FrameView {
  constructor(canvas, onDrawn) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.onDrawn = onDrawn;
    this.waiting = null; // newest frame not decoded yet: {header, blob}
    this.decoding = false;
    this.ready = null; // decoded, not drawn yet: {header, bitmap}
    this.raf = 0;
    this.stats = { received: 0, decoded: 0, drawn: 0, skipped: 0, lastStep: null, lastSize: 0 };
    this.disposed = false;
  }

  push(header, blob) {
    if (this.disposed) return;
    this.stats.received += 1;
    if (this.waiting) this.stats.skipped += 1;
    this.waiting = { header, blob };
    if (!this.decoding) this.decodeLoop();
  }

  async decodeLoop() {
    this.decoding = true;
    while (this.waiting && !this.disposed) {
      const { header, blob } = this.waiting;
      this.waiting = null;
      try {
        const bitmap = await createImageBitmap(blob);
        this.stats.decoded += 1;
        if (this.ready) {
          this.stats.skipped += 1;
          this.ready.bitmap.close();
        }
        this.ready = { header, bitmap };
        if (!this.raf) this.raf = requestAnimationFrame(() => this.draw());
      } catch {
        // A corrupt JPEG is skipped; the next frame replaces it.
      }
    }
    this.decoding = false;
  }

  draw() {
    this.raf = 0;
    const frame = this.ready;
    this.ready = null;
    if (!frame || this.disposed) return;
    const { bitmap, header } = frame;
    if (this.canvas.width !== bitmap.width || this.canvas.height !== bitmap.height) {
      this.canvas.width = bitmap.width;
      this.canvas.height = bitmap.height;
    }
    this.ctx.drawImage(bitmap, 0, 0);
    bitmap.close();
    this.stats.drawn += 1;
    this.stats.lastStep = header.step;
    this.stats.lastSize = header.size;
    this.canvas.dataset.step = String(header.step);
    this.canvas.dataset.drawn = String(this.stats.drawn);
    if (this.onDrawn) this.onDrawn(header);
  }

  dispose() {
    this.disposed = true;
    if (this.raf) cancelAnimationFrame(this.raf);
    if (this.ready) this.ready.bitmap.close();
    this.ready = null;
    this.waiting = null;
  }
}

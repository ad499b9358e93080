// The overhead map: course obstacles (footprints in world metres), start, goal, the robot's
// trajectory and pose. World frame: x forward from the start, y to the left; drawn x right, y up.
// `follow: true` gives a heading-up view centred on the robot (the chase fallback).

const FOLLOW_HALF_SPAN_M = 2.5;

export class MapView {
  constructor(canvas, { follow = false } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.follow = follow;
    this.course = null;
    this.points = [];
    this.markers = [];
    this.highlight = null;
    this.pose = null;
    this.raf = 0;
    this.observer = new ResizeObserver(() => this.schedule());
    this.observer.observe(canvas);
  }

  setCourse(course) {
    this.course = course;
    this.schedule();
  }

  setTrajectory(points) {
    this.points = [];
    for (const p of points) this.addPose(p, false);
    this.schedule();
  }

  addPose(p, draw = true) {
    if (!p || typeof p.x !== "number") return;
    const last = this.points[this.points.length - 1];
    if (!last || Math.hypot(last.x - p.x, last.y - p.y) > 0.01) this.points.push({ x: p.x, y: p.y });
    this.pose = p;
    if (draw) this.schedule();
  }

  setMarkers(markers) {
    this.markers = markers;
    this.schedule();
  }

  setHighlight(marker) {
    this.highlight = marker;
    if (marker && marker.pose) this.pose = marker.pose;
    this.schedule();
  }

  schedule() {
    if (!this.raf) this.raf = requestAnimationFrame(() => this.draw());
  }

  dispose() {
    this.observer.disconnect();
    if (this.raf) cancelAnimationFrame(this.raf);
  }

  bounds() {
    if (this.course && Array.isArray(this.course.bounds) && this.course.bounds.length === 4) {
      const [x0, x1, y0, y1] = this.course.bounds;
      return { x0, x1, y0, y1 };
    }
    const xs = this.points.map((p) => p.x).concat([0]);
    const ys = this.points.map((p) => p.y).concat([0]);
    const pad = 1;
    return { x0: Math.min(...xs) - pad, x1: Math.max(...xs) + pad, y0: Math.min(...ys) - pad, y1: Math.max(...ys) + pad };
  }

  draw() {
    this.raf = 0;
    const { canvas, ctx } = this;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const hgt = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== hgt) {
      canvas.width = w;
      canvas.height = hgt;
    }
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#0b0d11";
    ctx.fillRect(0, 0, w, hgt);
    let scale;
    let toScreen;
    if (this.follow && this.pose) {
      scale = Math.min(w, hgt) / (2 * FOLLOW_HALF_SPAN_M);
      const { x: px, y: py, yaw } = this.pose;
      const c = Math.cos(-yaw + Math.PI / 2);
      const s = Math.sin(-yaw + Math.PI / 2);
      toScreen = (x, y) => {
        const dx = x - px;
        const dy = y - py;
        const rx = dx * c - dy * s;
        const ry = dx * s + dy * c;
        return [w / 2 + rx * scale, hgt * 0.62 - ry * scale];
      };
    } else {
      const b = this.bounds();
      const margin = 12 * dpr;
      scale = Math.min((w - 2 * margin) / (b.x1 - b.x0 || 1), (hgt - 2 * margin) / (b.y1 - b.y0 || 1));
      const ox = (w - (b.x1 - b.x0) * scale) / 2;
      const oy = (hgt - (b.y1 - b.y0) * scale) / 2;
      toScreen = (x, y) => [ox + (x - b.x0) * scale, hgt - oy - (y - b.y0) * scale];
    }
    this.drawGrid(toScreen, scale, w, hgt, dpr);
    this.drawCourse(toScreen, scale, dpr);
    this.drawTrajectory(toScreen, dpr);
    this.drawRobot(toScreen, scale, dpr);
    this.drawScale(scale, w, hgt, dpr);
  }

  drawGrid(toScreen, scale, w, hgt, dpr) {
    const { ctx } = this;
    const span = Math.ceil(Math.max(w, hgt) / scale) + 2;
    const cx = this.pose ? Math.round(this.pose.x) : 0;
    const cy = this.pose ? Math.round(this.pose.y) : 0;
    ctx.strokeStyle = "#171b23";
    ctx.lineWidth = dpr;
    ctx.beginPath();
    for (let i = -span; i <= span; i++) {
      let [a, b] = [toScreen(cx + i, cy - span), toScreen(cx + i, cy + span)];
      ctx.moveTo(...a);
      ctx.lineTo(...b);
      [a, b] = [toScreen(cx - span, cy + i), toScreen(cx + span, cy + i)];
      ctx.moveTo(...a);
      ctx.lineTo(...b);
    }
    ctx.stroke();
  }

  drawCourse(toScreen, scale, dpr) {
    const { ctx, course } = this;
    if (!course) return;
    for (const ob of course.obstacles || []) {
      const poly = ob.footprint || [];
      if (poly.length < 3) continue;
      const [r, g, b] = (ob.colour || [0.5, 0.5, 0.5]).map((v) => Math.round(v * 255));
      ctx.beginPath();
      poly.forEach(([x, y], i) => (i ? ctx.lineTo(...toScreen(x, y)) : ctx.moveTo(...toScreen(x, y))));
      ctx.closePath();
      ctx.fillStyle = `rgba(${r},${g},${b},${ob.kind === "wall" ? 0.55 : 0.38})`;
      ctx.fill();
      ctx.strokeStyle = `rgba(${r},${g},${b},0.9)`;
      ctx.lineWidth = dpr;
      ctx.stroke();
      if (ob.kind !== "wall" && scale > 25 * dpr) {
        const [tx, ty] = toScreen(ob.x, ob.y);
        ctx.fillStyle = "#c6ccd8";
        ctx.font = `${10 * dpr}px system-ui, sans-serif`;
        ctx.textAlign = "center";
        ctx.fillText(`${ob.name || ob.kind} ${Number(ob.height).toFixed(2)} m`, tx, ty);
      }
    }
    if (course.start) {
      const [sx, sy] = toScreen(course.start.x, course.start.y);
      ctx.strokeStyle = "#8891a3";
      ctx.lineWidth = 1.5 * dpr;
      ctx.strokeRect(sx - 5 * dpr, sy - 5 * dpr, 10 * dpr, 10 * dpr);
    }
    if (course.goal) {
      const [gx, gy] = toScreen(course.goal.x, course.goal.y);
      ctx.beginPath();
      ctx.arc(gx, gy, Math.max(4 * dpr, (course.goal.radius || 0.3) * scale), 0, Math.PI * 2);
      ctx.fillStyle = "rgba(255,77,79,0.15)";
      ctx.fill();
      ctx.strokeStyle = "#ff4d4f";
      ctx.setLineDash([4 * dpr, 3 * dpr]);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.beginPath();
      ctx.arc(gx, gy, 3.5 * dpr, 0, Math.PI * 2);
      ctx.fillStyle = "#ff4d4f";
      ctx.fill();
    }
  }

  drawTrajectory(toScreen, dpr) {
    const { ctx, points } = this;
    if (points.length > 1) {
      ctx.beginPath();
      points.forEach((p, i) => (i ? ctx.lineTo(...toScreen(p.x, p.y)) : ctx.moveTo(...toScreen(p.x, p.y))));
      ctx.strokeStyle = "#4cc2ff";
      ctx.lineWidth = 2 * dpr;
      ctx.lineJoin = "round";
      ctx.stroke();
    }
    for (const m of this.markers) {
      const [mx, my] = toScreen(m.x, m.y);
      const on = this.highlight && this.highlight.index === m.index;
      ctx.beginPath();
      ctx.arc(mx, my, (on ? 5 : 2.5) * dpr, 0, Math.PI * 2);
      ctx.fillStyle = on ? "#ffffff" : m.color || "#4cc2ff";
      ctx.fill();
    }
  }

  drawRobot(toScreen, scale, dpr) {
    const { ctx, pose } = this;
    if (!pose) return;
    const [rx, ry] = toScreen(pose.x, pose.y);
    const ahead = toScreen(pose.x + Math.cos(pose.yaw) * 0.35, pose.y + Math.sin(pose.yaw) * 0.35);
    const angle = Math.atan2(ahead[1] - ry, ahead[0] - rx);
    const size = Math.max(7 * dpr, 0.32 * scale);
    ctx.save();
    ctx.translate(rx, ry);
    ctx.rotate(angle);
    ctx.beginPath();
    ctx.moveTo(size, 0);
    ctx.lineTo(-size * 0.6, size * 0.55);
    ctx.lineTo(-size * 0.6, -size * 0.55);
    ctx.closePath();
    ctx.fillStyle = "#f5f7fa";
    ctx.fill();
    ctx.strokeStyle = "#0b0d11";
    ctx.lineWidth = dpr;
    ctx.stroke();
    ctx.restore();
  }

  drawScale(scale, w, hgt, dpr) {
    const { ctx } = this;
    const x = 10 * dpr;
    const y = hgt - 10 * dpr;
    ctx.strokeStyle = "#8891a3";
    ctx.lineWidth = 2 * dpr;
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(x + scale, y);
    ctx.stroke();
    ctx.fillStyle = "#8891a3";
    ctx.font = `${10 * dpr}px system-ui, sans-serif`;
    ctx.textAlign = "left";
    ctx.fillText("1 m", x, y - 5 * dpr);
  }
}

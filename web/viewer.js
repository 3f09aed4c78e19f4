// The 3D view, on three.js (vendored from npm by web/build.sh, loaded through the page's
// import map). three.js over hand-written WebGL2 because the page grows into picking
// edges for layout editing (raycasting), field glyphs and several overlays, which
// three.js gives tested and small; the cost is ~0.45 MB gzipped of JS, cached.
//
// Layers, each toggled by `setVisible`: "input" (the imported mesh, shaded), "inputWire"
// (its triangle edges), "lines" (structure lines over it), "field" (the cross-field, a
// small cross per face), "singularities" (the field's singular vertices as dots coloured
// by index), "quads" (the quad mesh, shaded) and "wire" (its edges). The overlays (lines,
// field, singularities) lie on the input surface, which the quad mesh only approximates:
// they are drawn in a second pass whose depth test is against the input surface alone, so
// the quad mesh never hides them and the input's far side still does. `pickEdge` and
// `pickVertex` find the input edge or vertex under a click, for editing the layout.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { LineSegments2 } from "three/addons/lines/LineSegments2.js";
import { LineSegmentsGeometry } from "three/addons/lines/LineSegmentsGeometry.js";
import { LineMaterial } from "three/addons/lines/LineMaterial.js";

const COLORS = {
  input: 0xb8c4cf,
  inputWire: 0x3d4a56,
  quads: 0x8fc1a9,
  wire: 0x1b2a33,
  lines: 0xff7a1a,
  field: 0x52e0c4,
};

/** The layers drawn in the overlay pass, on top of the meshes. */
const OVERLAYS = new Set(["lines", "field", "singularities"]);

/** Singularity colours by index in quarters: +1 (valence 3), -1 (valence 5), other. */
export const SINGULARITY_COLORS = { 1: 0xff3355, [-1]: 0x3d7bff, other: 0xffd400 };

export class Viewer {
  /** @param {HTMLCanvasElement} canvas */
  constructor(canvas) {
    this.canvas = canvas;
    // Multisampling doubles the cost of every frame on a software rasteriser (SwiftShader,
    // llvmpipe: measured 0.7 s against 0.35 s per frame of a 100K-triangle result in
    // headless Chromium), where it is switched off; GPUs keep it.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !softwareRenderer(), preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x20262d);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
    this.camera.position.set(2.5, 2, 3);
    this.camera.add(new THREE.DirectionalLight(0xffffff, 2.2).translateX(1).translateY(2).translateZ(1.5));
    this.scene.add(this.camera, new THREE.HemisphereLight(0xf0f4ff, 0x4a4036, 1.1));
    this.overlay = new THREE.Scene();
    this.controls = new OrbitControls(this.camera, canvas);
    this.orbitButtons = { ...this.controls.mouseButtons };
    this.controls.enableDamping = true;
    this.layers = {};
    this.visible = { input: true, inputWire: false, lines: true, field: false, singularities: true, quads: true, wire: true };
    this.raycaster = new THREE.Raycaster();
    this.bounds = null;
    /** Canvas size in CSS pixels, which the wide-line material needs. */
    this.lineResolution = new THREE.Vector2(1, 1);
    // One material per layer for the page's lifetime: a new result only brings new
    // geometry, so no shader program is released and compiled again (compiling is what
    // stalls the main thread for a second on software GL).
    this.materials = {
      input: shadedMaterial(COLORS.input),
      quads: shadedMaterial(COLORS.quads),
      inputWire: new THREE.LineBasicMaterial({ color: COLORS.inputWire }),
      wire: new THREE.LineBasicMaterial({ color: COLORS.wire }),
      field: new THREE.LineBasicMaterial({ color: COLORS.field }),
      lines: new LineMaterial({ color: COLORS.lines, linewidth: 3, resolution: this.lineResolution }),
      singularities: new THREE.PointsMaterial({ size: 11, sizeAttenuation: false, vertexColors: true }),
      depthOnly: depthOnlyMaterial(),
    };
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    // Frames are drawn on demand (camera moves, new results, toggles), not continuously:
    // an idle page costs nothing, which matters on software GL and on battery.
    this.frame = 0;
    this.controls.addEventListener("change", () => this.redraw());
  }

  /** Schedules one frame; the controls ask for more while their damping settles. */
  redraw() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.controls.update();
      this.renderer.autoClear = true;
      this.renderer.render(this.scene, this.camera);
      this.renderer.autoClear = false;
      this.renderer.clearDepth();
      this.renderer.render(this.overlay, this.camera);
    });
  }

  /**
   * In edit mode the left button draws strokes (the page handles them) and the right
   * button orbits; otherwise the usual orbit controls.
   */
  setEditing(on) {
    this.controls.mouseButtons = on
      ? { LEFT: null, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.ROTATE }
      : { ...this.orbitButtons };
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.canvas;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    this.lineResolution.set(w, h);
    this.materials.lines.resolution.copy(this.lineResolution);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.redraw();
  }

  /**
   * Shows a pipeline result (RemeshResult from the worker), replacing the previous one;
   * the camera is fitted to it unless `keepCamera` (a re-run after an edit).
   */
  show(result, { keepCamera = false } = {}) {
    for (const object of [...Object.values(this.layers), this.depthOnly].filter(Boolean)) {
      object.removeFromParent();
      object.geometry.dispose();
    }
    this.layers = {};
    const m = this.materials;
    const input = indexedGeometry(result.input.positions, result.input.indices);
    this.layers.input = new THREE.Mesh(input, m.input);
    // The input surface writing depth only, for the overlay pass (see the top of the file).
    this.depthOnly = new THREE.Mesh(input, m.depthOnly);
    this.depthOnly.renderOrder = -1; // before the overlays it occludes
    this.overlay.add(this.depthOnly);
    this.layers.lines = new LineSegments2(wideSegments(result.lines), m.lines);
    this.layers.singularities = new THREE.Points(singularityDots(result), m.singularities);
    if (result.quads) {
      const quads = indexedGeometry(result.quads.positions, result.quads.triangles);
      this.layers.quads = new THREE.Mesh(quads, m.quads);
      const wire = indexedGeometry(result.quads.positions, result.quads.edges);
      this.layers.wire = new THREE.LineSegments(wire, m.wire);
    }
    for (const [name, object] of Object.entries(this.layers)) this.addLayer(name, object);
    this.result = result;
    this.ensureLazyLayers();
    input.computeBoundingSphere();
    this.bounds = input.boundingSphere;
    if (keepCamera) this.redraw();
    else this.fit();
  }

  /** Builds the layers that cost time on big meshes (input edges, field crosses) when first shown. */
  ensureLazyLayers() {
    if (!this.layers.input) return;
    if (!this.layers.inputWire && this.visible.inputWire) {
      const edges = new THREE.WireframeGeometry(this.layers.input.geometry);
      this.addLayer("inputWire", new THREE.LineSegments(edges, this.materials.inputWire));
    }
    if (!this.layers.field && this.visible.field) {
      // Two points per segment, in order: the positions are a LineSegments buffer as they are.
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(this.result.field.positions, 3));
      this.addLayer("field", new THREE.LineSegments(g, this.materials.field));
    }
  }

  addLayer(name, object) {
    object.visible = this.isShown(name);
    this.layers[name] = object;
    (OVERLAYS.has(name) ? this.overlay : this.scene).add(object);
  }

  /** Whether a layer is drawn: the input hides behind the quad mesh when both exist. */
  isShown(name) {
    const underQuads = Boolean(this.layers.quads) && this.visible.quads;
    if (name === "input" || name === "inputWire") return this.visible[name] && !underQuads;
    return this.visible[name];
  }

  setVisible(name, on) {
    this.visible[name] = on;
    this.ensureLazyLayers();
    for (const [layer, object] of Object.entries(this.layers)) object.visible = this.isShown(layer);
    this.redraw();
  }

  /**
   * The input edge nearest to the surface point under a click (client coordinates), as
   * its two vertex indices `[a, b]`, or null when the click misses the mesh.
   */
  pickEdge(clientX, clientY) {
    const hit = this.hit(clientX, clientY);
    if (!hit) return null;
    const { corners: [a, b, c], p, point } = hit;
    const sides = [[a, b, p[0], p[1]], [b, c, p[1], p[2]], [c, a, p[2], p[0]]];
    const distance = ([, , s, t]) => new THREE.Line3(s, t).closestPointToPoint(point, true, new THREE.Vector3()).distanceTo(point);
    const [va, vb] = sides.reduce((best, side) => (distance(side) < distance(best) ? side : best));
    return [va, vb];
  }

  /** The input vertex nearest to the surface point under client coordinates, or null on a miss. */
  pickVertex(clientX, clientY) {
    const hit = this.hit(clientX, clientY);
    if (!hit) return null;
    const d = hit.p.map((q) => q.distanceTo(hit.point));
    return hit.corners[d.indexOf(Math.min(...d))];
  }

  /** The input triangle under client coordinates: its corners, their positions and the hit point. */
  hit(clientX, clientY) {
    const input = this.layers.input;
    if (!input) return null;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const [hit] = this.raycaster.intersectObject(input);
    if (!hit) return null;
    const corners = [hit.face.a, hit.face.b, hit.face.c];
    const position = input.geometry.getAttribute("position");
    const p = corners.map((v) => new THREE.Vector3().fromBufferAttribute(position, v));
    return { corners, p, point: hit.point };
  }

  /** Moves the camera so the whole mesh fills the view, keeping the viewing direction. */
  fit() {
    if (!this.bounds) return;
    const { center, radius } = this.bounds;
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const distance = radius / Math.sin(Math.min(fov, fov * this.camera.aspect) / 2);
    const direction = this.camera.position.clone().sub(this.controls.target).normalize();
    this.controls.target.copy(center);
    this.camera.position.copy(center).addScaledVector(direction, distance * 1.05);
    this.camera.near = distance / 100;
    this.camera.far = distance * 10;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.redraw();
  }
}

function indexedGeometry(positions, indices) {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  g.setIndex(new THREE.BufferAttribute(indices, 1));
  return g;
}

/** Whether WebGL runs on a software rasteriser (the renderer string of a throwaway context). */
function softwareRenderer() {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return false;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software|lavapipe/i.test(name);
}

/** A flat-shaded surface, pushed back in depth so lines on it stay visible. */
function shadedMaterial(color) {
  return new THREE.MeshStandardMaterial({
    color,
    flatShading: true,
    roughness: 0.75,
    metalness: 0.05,
    side: THREE.DoubleSide,
    polygonOffset: true,
    polygonOffsetFactor: 1,
    polygonOffsetUnits: 1,
  });
}

/**
 * Polylines in compressed rows (`positions`, `offsets` into its vertices) as the geometry
 * of segments drawn 3 pixels wide (WebGL draws plain lines 1 pixel wide), so the structure
 * lines stand out.
 */
function wideSegments({ positions, offsets }) {
  const ends = [];
  for (let l = 0; l + 1 < offsets.length; l++) {
    for (let v = offsets[l]; v + 1 < offsets[l + 1]; v++) {
      ends.push(...positions.subarray(3 * v, 3 * v + 6));
    }
  }
  return new LineSegmentsGeometry().setPositions(ends);
}

/** The geometry of the field's singular vertices as dots coloured by index (SINGULARITY_COLORS). */
function singularityDots({ input, report }) {
  const singular = report.field.singular_vertices;
  const positions = new Float32Array(3 * singular.length);
  const colors = new Float32Array(3 * singular.length);
  const color = new THREE.Color();
  singular.forEach(({ vertex, index }, i) => {
    positions.set(input.positions.subarray(3 * vertex, 3 * vertex + 3), 3 * i);
    color.setHex(SINGULARITY_COLORS[Math.round(index * 4)] ?? SINGULARITY_COLORS.other);
    colors.set([color.r, color.g, color.b], 3 * i);
  });
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  g.setAttribute("color", new THREE.BufferAttribute(colors, 3));
  return g;
}

/**
 * The input surface writing depth only, pushed back a little: the overlay pass tests
 * against it, so overlays on the surface pass and the surface's far side hides them.
 */
function depthOnlyMaterial() {
  return new THREE.MeshBasicMaterial({
    colorWrite: false,
    side: THREE.DoubleSide,
    polygonOffset: true,
    polygonOffsetFactor: 1,
    polygonOffsetUnits: 1,
  });
}

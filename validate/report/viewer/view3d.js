// The report's 3-D replay (validate/report/view3d.py writes its data): every element of class
// "view3d" gets a three.js scene of the model's geoms, posed by the recorded trajectories,
// the first track solid and the others ghosted; play/pause, a time slider, speed, the
// frame of the largest divergence, orbit/pan/zoom (three.js's OrbitControls). A classic
// script: it runs from file://, after three.bundle.min.js has set window.BGCRANE_THREE.
(function () {
  "use strict";
  const T = window.BGCRANE_THREE;
  if (!T) return;
  const PALETTE = [0x7f7f7f, 0x595959, 0x1f77b4, 0xff7f0e, 0x2ca02c, 0x9467bd, 0x8c564b, 0xe377c2, 0x17becf];
  const TENDON_COLOURS = { wire: 0x111111 };

  function geometry(g) {
    const s = g.s;
    switch (g.k) {
      case "box":
        return new T.BoxGeometry(2 * s[0], 2 * s[1], 2 * s[2]);
      case "sphere":
        return new T.SphereGeometry(s[0], 32, 16);
      case "ellipsoid": {
        const geo = new T.SphereGeometry(1, 32, 16);
        geo.scale(s[0], s[1], s[2]);
        return geo;
      }
      case "cylinder": // MuJoCo's axis is z, three.js's is y
        return new T.CylinderGeometry(s[0], s[0], 2 * s[1], 32).rotateX(Math.PI / 2);
      case "capsule":
        return new T.CapsuleGeometry(s[0], 2 * s[1], 8, 24).rotateX(Math.PI / 2);
      case "mesh": {
        const geo = new T.BufferGeometry();
        geo.setAttribute("position", new T.Float32BufferAttribute(g.v, 3));
        geo.setIndex(g.f);
        geo.computeVertexNormals();
        return geo;
      }
      default:
        return null; // a plane or height field: the grid stands for the floor
    }
  }

  function material(colour, ghost) {
    return new T.MeshStandardMaterial({
      color: colour,
      roughness: 0.7,
      metalness: 0.05,
      transparent: ghost,
      opacity: ghost ? 0.3 : 1.0,
      depthWrite: !ghost,
    });
  }

  // The pose of body b at time t: positions linear, orientations normalized-linear between
  // the two kept frames around t (validate/report/view3d.py measures the error of exactly this).
  function pose(data, track, b, t, outPos, outQuat) {
    const ts = data.t;
    let lo = 0;
    let hi = ts.length - 1;
    if (t <= ts[0]) hi = 0;
    else if (t >= ts[hi]) lo = hi;
    else {
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (ts[mid] <= t) lo = mid;
        else hi = mid;
      }
    }
    const a = hi === lo ? 0 : (t - ts[lo]) / (ts[hi] - ts[lo]);
    const nb = data.bodies.length;
    const p = track.pos;
    const q = track.quat;
    const i0 = (lo * nb + b) * 3;
    const i1 = (hi * nb + b) * 3;
    outPos.set(
      p[i0] + a * (p[i1] - p[i0]),
      p[i0 + 1] + a * (p[i1 + 1] - p[i0 + 1]),
      p[i0 + 2] + a * (p[i1 + 2] - p[i0 + 2])
    );
    const j0 = (lo * nb + b) * 4;
    const j1 = (hi * nb + b) * 4;
    const dot = q[j0] * q[j1] + q[j0 + 1] * q[j1 + 1] + q[j0 + 2] * q[j1 + 2] + q[j0 + 3] * q[j1 + 3];
    const sign = dot < 0 ? -1 : 1;
    const w = q[j0] + a * (sign * q[j1] - q[j0]);
    const x = q[j0 + 1] + a * (sign * q[j1 + 1] - q[j0 + 1]);
    const y = q[j0 + 2] + a * (sign * q[j1 + 2] - q[j0 + 2]);
    const z = q[j0 + 3] + a * (sign * q[j1 + 3] - q[j0 + 3]);
    outQuat.set(x, y, z, w).normalize(); // three.js orders (x, y, z, w); MuJoCo (w, x, y, z)
  }

  // No WebGL context (a browser or a machine without it): the controls go, a one-line
  // message says why, and the view's figure (the GIF, or the scenario's plot) stands in.
  function fallBack(root, why) {
    const controls = root.querySelector(".v3d-controls");
    if (controls) controls.remove();
    const holder = root.querySelector(".v3d-canvas");
    holder.textContent = "";
    const msg = document.createElement("p");
    msg.className = "warn v3d-nogl";
    msg.textContent = "No 3-D view: " + why +
      (root.dataset.fallbackSrc ? "; the figure below instead." : ".");
    holder.appendChild(msg);
    if (root.dataset.fallbackSrc) {
      const fig = document.createElement("figure");
      const img = document.createElement("img");
      img.src = root.dataset.fallbackSrc;
      img.alt = root.dataset.fallbackCaption || "";
      const cap = document.createElement("figcaption");
      cap.textContent = root.dataset.fallbackCaption || "";
      fig.appendChild(img);
      fig.appendChild(cap);
      holder.appendChild(fig);
    }
    root.dataset.ready = "fallback";
  }

  function webglWorks() {
    try {
      const c = document.createElement("canvas");
      return !!(c.getContext("webgl2") || c.getContext("webgl"));
    } catch (e) {
      return false;
    }
  }

  function init(root) {
    if (!webglWorks()) {
      fallBack(root, "this browser gave no WebGL context");
      return;
    }
    const data = JSON.parse(document.getElementById(root.dataset.scene).textContent);
    const holder = root.querySelector(".v3d-canvas");
    const width = holder.clientWidth || 800;
    const height = Math.round(width * 0.6);
    let renderer;
    try {
      renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      fallBack(root, "no WebGL context (" + String((e && e.message) || e) + ")");
      return;
    }
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(width, height);
    holder.appendChild(renderer.domElement);
    const scene = new T.Scene();
    scene.background = new T.Color(0xf4f6f8);
    scene.add(new T.AmbientLight(0xffffff, 1.2));
    const sun = new T.DirectionalLight(0xffffff, 2.0);
    sun.position.set(30, -40, 60);
    scene.add(sun);
    const lo = data.bounds[0];
    const hi = data.bounds[1];
    const centre = new T.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1);
    if (data.sea) {
      // The sea surface, still and see-through, in place of the grid.
      const size = 6 * span;
      const sea = new T.Mesh(
        new T.PlaneGeometry(size, size),
        new T.MeshStandardMaterial({ color: 0x2f6f9f, transparent: true, opacity: 0.35,
          depthWrite: false, side: T.DoubleSide, roughness: 0.4 })
      );
      sea.position.set(centre.x, centre.y, data.sea.z);
      sea.renderOrder = -1;
      scene.add(sea);
    } else {
      const grid = new T.GridHelper(2 * Math.ceil(span), 2 * Math.ceil(span / 2), 0x9aa4ae, 0xd0d7de);
      grid.rotation.x = Math.PI / 2; // three.js's grid lies in x-z; MuJoCo's floor is x-y
      grid.position.set(centre.x, centre.y, 0);
      // Drawn first and writing no depth: a reference, never hiding what hangs below z = 0.
      grid.material.transparent = true;
      grid.material.opacity = 0.6;
      grid.material.depthWrite = false;
      grid.renderOrder = -1;
      scene.add(grid);
    }
    const camera = new T.PerspectiveCamera(40, width / height, 0.05, 50 * span);
    camera.up.set(0, 0, 1);
    camera.position.set(centre.x + 1.1 * span, centre.y - 1.9 * span, centre.z + 0.8 * span);
    const controls = new T.OrbitControls(camera, renderer.domElement);
    controls.target.copy(centre);
    controls.update();

    const nb = data.bodies.length;
    const tracks = data.tracks.map(function (track, ti) {
      const ghost = ti > 0;
      const bodies = [];
      for (let b = 0; b < nb; b++) {
        const group = new T.Group();
        group.matrixAutoUpdate = true;
        scene.add(group);
        bodies.push(group);
      }
      data.geoms.forEach(function (g) {
        const geo = geometry(g);
        if (!geo) return;
        let mat;
        if (g.c) { // its own colour, see-through (the vessel's deck): drawn once, solid track's
          if (ghost) return;
          mat = material(new T.Color(g.c[0], g.c[1], g.c[2]), true);
          mat.opacity = g.c[3];
        } else {
          mat = material(PALETTE[g.b % PALETTE.length], ghost);
        }
        const mesh = new T.Mesh(geo, mat);
        mesh.position.set(g.p[0], g.p[1], g.p[2]);
        mesh.quaternion.set(g.q[1], g.q[2], g.q[3], g.q[0]);
        bodies[g.b].add(mesh);
      });
      const tendons = data.tendons.map(function (td) {
        const colour = TENDON_COLOURS[td.n] !== undefined ? TENDON_COLOURS[td.n] : 0xd62728;
        const geo = new T.CylinderGeometry(1, 1, 1, 12);
        const segs = [];
        for (let i = 0; i + 1 < td.pts.length; i++) {
          const m = new T.Mesh(geo, material(colour, ghost));
          scene.add(m);
          segs.push(m);
        }
        return { def: td, segs: segs };
      });
      return { data: track, bodies: bodies, tendons: tendons };
    });

    const slider = root.querySelector(".v3d-time");
    const label = root.querySelector(".v3d-label");
    const play = root.querySelector(".v3d-play");
    const speed = root.querySelector(".v3d-speed");
    const t0 = data.t[0];
    const t1 = data.t[data.t.length - 1];
    const pos = new T.Vector3();
    const quat = new T.Quaternion();
    const yAxis = new T.Vector3(0, 1, 0);
    const a = new T.Vector3();
    const d = new T.Vector3();
    let now = t0;

    function site(track, b, local, out) {
      out.set(local[0], local[1], local[2]).applyQuaternion(track.bodies[b].quaternion);
      return out.add(track.bodies[b].position);
    }

    function setTime(t) {
      now = Math.min(Math.max(t, t0), t1);
      tracks.forEach(function (track) {
        for (let b = 1; b < nb; b++) {
          pose(data, track.data, b, now, pos, quat);
          track.bodies[b].position.copy(pos);
          track.bodies[b].quaternion.copy(quat);
        }
        track.tendons.forEach(function (td) {
          const pts = td.def.pts;
          td.segs.forEach(function (m, i) {
            site(track, pts[i][0], pts[i][1], a);
            site(track, pts[i + 1][0], pts[i + 1][1], d);
            d.sub(a);
            const len = d.length();
            m.position.copy(a).addScaledVector(d, 0.5);
            m.quaternion.setFromUnitVectors(yAxis, d.clone().normalize());
            m.scale.set(td.def.w, Math.max(len, 1e-6), td.def.w);
          });
        });
      });
      slider.value = String(Math.round((1000 * (now - t0)) / (t1 - t0)));
      label.textContent = "t = " + now.toFixed(2) + " s";
      renderer.render(scene, camera);
    }

    let playing = false;
    let last = null;
    function tick(stamp) {
      if (!playing) return;
      if (last !== null) {
        let t = now + ((stamp - last) / 1000) * Number(speed.value);
        if (t > t1) t = t0;
        setTime(t);
      }
      last = stamp;
      requestAnimationFrame(tick);
    }
    play.addEventListener("click", function () {
      playing = !playing;
      play.textContent = playing ? "pause" : "play";
      last = null;
      if (playing) requestAnimationFrame(tick);
    });
    slider.addEventListener("input", function () {
      setTime(t0 + (Number(slider.value) / 1000) * (t1 - t0));
    });
    root.querySelectorAll(".v3d-track").forEach(function (box) {
      box.addEventListener("change", function () {
        const track = tracks[Number(box.dataset.track)];
        track.bodies.forEach(function (g) { g.visible = box.checked; });
        track.tendons.forEach(function (td) { td.segs.forEach(function (m) { m.visible = box.checked; }); });
        renderer.render(scene, camera);
      });
    });
    const worst = root.querySelector(".v3d-worst");
    if (worst) worst.addEventListener("click", function () { setTime(data.worst_t); });
    controls.addEventListener("change", function () { renderer.render(scene, camera); });

    // For the browser test: where a body of a track is drawn, in CSS pixels of the canvas.
    root.bgcraneView = {
      setTime: setTime,
      project: function (trackIndex, bodyIndex, sideways) {
        const p = tracks[trackIndex].bodies[bodyIndex].position.clone();
        if (sideways) { // that many metres along the camera's right, in the view's plane
          p.addScaledVector(new T.Vector3().setFromMatrixColumn(camera.matrixWorld, 0), sideways);
        }
        p.project(camera);
        return [((p.x + 1) / 2) * width, ((1 - p.y) / 2) * height];
      },
      position: function (trackIndex, bodyIndex) {
        return tracks[trackIndex].bodies[bodyIndex].position.toArray();
      },
      time: function () { return now; },
    };
    setTime(t0);
    root.dataset.ready = "1";
  }

  document.querySelectorAll(".view3d").forEach(function (root) {
    try {
      init(root);
    } catch (e) {
      console.error(e); // one view's failure leaves the others drawn
      fallBack(root, "the viewer failed (" + String((e && e.message) || e) + ")");
    }
  });
})();

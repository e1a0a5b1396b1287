// The front end of repac_dashboard.meshcat_widget.MeshcatWidget (an anywidget ES module).
//
// Loads meshcat's viewer bundle (sent by the kernel as the `_viewer_js` trait, once per page),
// makes a MeshCat.Viewer in the widget's element and feeds it the packed meshcat commands that
// arrive as binary buffers of custom comm messages. Says "ready" on every render so the kernel
// replays the whole scene to this view.

function meshcatModule(source) {
  if (!globalThis.__repacMeshCat) {
    // the bundle is UMD: give it a CommonJS `module` to fill, and no AMD `define`
    const module = { exports: {} };
    new Function("module", "exports", "define", source)(module, module.exports, undefined);
    globalThis.__repacMeshCat = module.exports;
  }
  return globalThis.__repacMeshCat;
}

function bytes(buffer) {
  return buffer instanceof ArrayBuffer
    ? new Uint8Array(buffer)
    : new Uint8Array(buffer.buffer, buffer.byteOffset, buffer.byteLength);
}

function render({ model, el }) {
  const MeshCat = meshcatModule(model.get("_viewer_js"));
  const pane = document.createElement("div");
  pane.className = "repac-meshcat-pane";
  // sized by its container, never by its canvas (in a flex row the canvas would widen the box it fills)
  pane.style.cssText = `position:relative;width:100%;min-width:0;height:${model.get("height")}px;` +
    "overflow:hidden;border:1px solid #ccc;box-sizing:border-box";
  el.classList.add("repac-meshcat-widget");
  el.appendChild(pane);
  const viewer = new MeshCat.Viewer(pane);
  viewer.renderer.domElement.style.cssText = "position:absolute;top:0;left:0;display:block";
  pane.meshcatViewer = viewer; // for tests and the curious: the scene tree is viewer.scene_tree
  let received = 0;
  // meshcat sizes its canvas to the window's height on window resizes: keep it to the pane's
  let size = "";
  const fit = () => {
    const width = pane.clientWidth || 1, height = pane.clientHeight || 1;
    if (`${width}x${height}` === size) return;
    size = `${width}x${height}`;
    viewer.set_3d_pane_size(width, height);
  };
  const resized = () => setTimeout(() => { size = ""; fit(); }, 0);
  const observer = new ResizeObserver(fit);
  observer.observe(pane);
  window.addEventListener("resize", resized);
  fit();

  const onMessage = (msg, buffers) => {
    if (!msg || msg.kind !== "commands") return;
    for (const buffer of buffers || []) {
      viewer.handle_command_bytearray(bytes(buffer));
    }
    received += (buffers || []).length;
    pane.dataset.commands = String(received);
  };
  model.on("msg:custom", onMessage);
  model.send({ kind: "ready" });
  return () => {
    model.off("msg:custom", onMessage);
    observer.disconnect();
    window.removeEventListener("resize", resized);
  };
}

export default { render };

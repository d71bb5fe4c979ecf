// Run under Node: `node three_probe.mjs JOBS.json OUT.json`. Loads each .glb of JOBS.json with three.js's
// GLTFLoader and writes what three.js makes of it to OUT.json:
//
//     {"file": F, "frames": [f, …]}
//         ──▶ {"rest": vertices (V, 3) before any animation, "bones": {name: world position},
//              "posed": {f: vertices (V, 3) at frame f, t = f / 30 s},
//              "materials": [{"material": name, "map": {"mimeType", "base64"} or null, "uv": flat UVs}, …]}
//
// Vertices are world positions (SkinnedMesh.getVertexPosition, which applies the bones, then the
// mesh's world matrix), every skinned mesh in scene order, every primitive's vertices in order.
// No browser: a .glb carries its buffer, and nothing is drawn.
import { readFileSync, writeFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const FPS = 30;

// Node has no image decoder for GLTFLoader to hand an embedded image to: this plugin's loadTexture (the
// loader's hook for textures) gives each texture the image's bytes instead, which the test decodes.
class ImageBytes {
    constructor(parser) { this.parser = parser; this.name = 'image_bytes'; }

    async loadTexture(index) {
        const json = this.parser.json;
        const image = json.images[json.textures[index].source];
        const view = await this.parser.getDependency('bufferView', image.bufferView);
        const texture = new THREE.Texture();
        texture.userData = { mimeType: image.mimeType, base64: Buffer.from(view).toString('base64') };
        return texture;
    }
}

function load(file) {
    const bytes = readFileSync(file);
    const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    const loader = new GLTFLoader().register((parser) => new ImageBytes(parser));
    return new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
}

function materials(scene) {
    const out = [];
    scene.traverse((object) => {
        if (!object.isMesh) return;
        const uv = object.geometry.attributes.uv;
        out.push({
            material: object.material.name, map: object.material.map ? object.material.map.userData : null,
            vertexColors: object.material.vertexColors, uv: uv ? Array.from(uv.array) : null,
        });
    });
    return out;
}

function vertices(scene) {
    scene.updateMatrixWorld(true);
    const out = [];
    const v = new THREE.Vector3();
    scene.traverse((object) => {
        if (!object.isMesh) return;
        if (object.isSkinnedMesh) object.skeleton.update();
        const count = object.geometry.attributes.position.count;
        for (let i = 0; i < count; i++) {
            object.getVertexPosition(i, v);      // skinned, in the mesh's own frame
            v.applyMatrix4(object.matrixWorld);
            out.push([v.x, v.y, v.z]);
        }
    });
    return out;
}

async function probe(job) {
    const gltf = await load(job.file);
    const scene = gltf.scene;
    const result = { posed: {}, bones: {} };
    result.rest = vertices(scene);
    result.materials = materials(scene);
    scene.traverse((object) => {
        if (object.isBone) {
            const p = new THREE.Vector3().setFromMatrixPosition(object.matrixWorld);
            result.bones[object.name] = [p.x, p.y, p.z];
        }
    });
    const mixer = new THREE.AnimationMixer(scene);
    for (const clip of gltf.animations) mixer.clipAction(clip).play();
    for (const f of job.frames) {
        mixer.setTime(f / FPS);
        result.posed[String(f)] = vertices(scene);
    }
    return result;
}

const [jobsPath, outPath] = process.argv.slice(2);
const results = [];
for (const job of JSON.parse(readFileSync(jobsPath, 'utf8'))) {
    try {
        results.push({ ok: true, ...(await probe(job)) });
    } catch (error) {
        results.push({ ok: false, error: String(error && error.stack || error) });
    }
}
writeFileSync(outPath, JSON.stringify(results));

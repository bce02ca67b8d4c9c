// Boxes with Lambert shading (optionally sunlit with a shadow map and procedural textures), the
// sky and the shadow-map depth pass. The main passes write colour and the per-object id.

struct Camera {
    clip_from_world: mat4x4<f32>,
    // Columns: the camera's x, y, z axes in ENU, then its position.
    world_from_camera: mat4x4<f32>,
    light_from_world: mat4x4<f32>,
    // f, c_x, c_y of the rendered (pinhole) image, shadow-map texel size in metres.
    intrinsics: vec4<f32>,
    // xyz: unit vector towards the light.
    to_sun: vec4<f32>,
    // x: 1 when the shadow map covers the scene (the sun may have nothing to shadow).
    flags: vec4<u32>,
};

// Fixed per pipeline, so that an option that is off costs nothing (CPU rasterisers execute
// both sides of a branch on a uniform).
override TEXTURES: bool = false;
override SUN: bool = false;
@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
// 256 × 256 texels of white noise in [0, 1], tiled: value noise by bilinear filtering.
@group(0) @binding(3) var noise_texture: texture_2d<f32>;
@group(0) @binding(4) var noise_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) centre: vec3<f32>,
    @location(3) half_extents: vec3<f32>,
    @location(4) yaw: f32,
    @location(5) colour: vec3<f32>,
    @location(6) id: u32,
    @location(7) surface: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) @interpolate(flat) id: u32,
    @location(4) @interpolate(flat) surface: u32,
    // Position in the box's own axes, metres from its centre, and the box's half height.
    @location(5) local: vec3<f32>,
    @location(6) local_normal: vec3<f32>,
    @location(7) @interpolate(flat) half_height: f32,
};

fn place(v: VertexIn) -> vec3<f32> {
    let c = cos(v.yaw);
    let s = sin(v.yaw);
    let local = v.position * v.half_extents;
    return v.centre + vec3<f32>(c * local.x - s * local.y, s * local.x + c * local.y, local.z);
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let c = cos(v.yaw);
    let s = sin(v.yaw);
    let world = place(v);
    var out: VertexOut;
    out.clip = cam.clip_from_world * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = vec3<f32>(c * v.normal.x - s * v.normal.y, s * v.normal.x + c * v.normal.y, v.normal.z);
    out.colour = v.colour;
    if (TEXTURES && v.surface == 2u) {
        // A building's facade colour from the palette, by its id.
        out.colour = palette(u32(hash2(vec2<i32>(i32(v.id), 7), 3u) * 6.0));
    }
    out.id = v.id;
    out.surface = v.surface;
    out.local = v.position * v.half_extents;
    out.local_normal = v.normal;
    out.half_height = v.half_extents.z;
    return out;
}

// The shadow pass: every box but the ground (surface 1), seen from the sun.
@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    if (v.surface == 1u) {
        return vec4<f32>(2.0, 2.0, 2.0, 1.0);
    }
    return cam.light_from_world * vec4<f32>(place(v), 1.0);
}

// A 2D integer hash (PCG-style) to [0, 1).
fn hash2(p: vec2<i32>, salt: u32) -> f32 {
    var h = bitcast<u32>(p.x) * 1664525u + bitcast<u32>(p.y) * 22695477u + salt * 2654435761u;
    h = h ^ (h >> 16u);
    h = h * 2246822519u;
    h = h ^ (h >> 13u);
    h = h * 3266489917u;
    h = h ^ (h >> 16u);
    return f32(h >> 8u) / 16777216.0;
}

// Smooth value noise in [0, 1]: the noise texture, bilinearly filtered, at one texel per unit
// of x; `salt` shifts to an unrelated part of the tile.
fn value_noise(x: vec2<f32>, salt: u32) -> f32 {
    let offset = vec2<f32>(f32(salt % 16u), f32((salt / 16u) % 16u)) * 16.37;
    return textureSampleLevel(noise_texture, noise_sampler, (x + offset) / 256.0, 0.0).r;
}

// White noise in [0, 1]: the noise texel under x (one per unit of x), unfiltered — grain, at a
// fraction of a filtered sample's cost on a CPU rasteriser.
fn grain_noise(x: vec2<f32>, salt: u32) -> f32 {
    let texel = (vec2<i32>(floor(x)) + vec2<i32>(i32(salt * 37u), i32(salt * 101u))) & vec2<i32>(255);
    return textureLoad(noise_texture, texel, 0).r;
}

fn palette(k: u32) -> vec3<f32> {
    var colours = array<vec3<f32>, 6>(
    vec3<f32>(0.80, 0.76, 0.70),
    vec3<f32>(0.62, 0.63, 0.65),
    vec3<f32>(0.60, 0.29, 0.22),
    vec3<f32>(0.85, 0.78, 0.58),
    vec3<f32>(0.88, 0.88, 0.86),
        vec3<f32>(0.40, 0.38, 0.37),
    );
    return colours[k % 6u];
}

// The textured albedo of a fragment.
fn textured(i: VertexOut) -> vec3<f32> {
    if (i.surface == 1u) {
        // Asphalt: grain and large lighter patches.
        let grain = grain_noise(i.world.xy * 3.0, 11u);
        let patches = value_noise(i.world.xy / 18.0, 12u);
        var asphalt = vec3<f32>(0.30, 0.31, 0.32) * (0.85 + 0.3 * grain);
        if (patches > 0.7) {
            asphalt = vec3<f32>(0.40, 0.40, 0.38) * (0.9 + 0.2 * grain);
        }
        return asphalt;
    }
    if (i.surface != 2u) {
        return i.colour;
    }
    // A building, in its facade colour (chosen per building in the vertex shader).
    let base = i.colour;
    let n = i.local_normal;
    if (n.z > 0.5) {
        // Roof: gravel.
        return base * (0.7 + 0.2 * grain_noise(i.local.xy * 4.0, i.id));
    }
    // Wall: floors every 3.2 m, window columns every 2.6 m along the wall.
    let along = select(i.local.y, i.local.x, abs(n.y) > 0.5);
    let height = i.local.z + i.half_height;
    let floor_f = fract(height / 3.2);
    let column_f = fract(along / 2.6);
    let window = height > 3.2 && floor_f > 0.3 && floor_f < 0.85 && column_f > 0.2 && column_f < 0.8;
    if (window) {
        let cell = vec2<i32>(i32(floor(along / 2.6)), i32(floor(height / 3.2)));
        let lit = hash2(cell, i.id);
        return vec3<f32>(0.16, 0.20, 0.26) + vec3<f32>(0.25, 0.22, 0.12) * step(0.85, lit);
    }
    return base * (0.92 + 0.08 * grain_noise(vec2<f32>(along, height) * 3.0, i.id));
}

// Share of the sun that reaches a point (1: lit), 4-tap comparison filtered.
fn sunlight(world: vec3<f32>, normal: vec3<f32>) -> f32 {
    // Offset along the normal by 1.5 shadow-map texels against self-shadowing.
    let p = cam.light_from_world * vec4<f32>(world + normal * (1.5 * cam.intrinsics.w), 1.0);
    let uv = vec2<f32>(0.5 + 0.5 * p.x, 0.5 - 0.5 * p.y);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || p.z > 1.0) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, p.z - 0.0005);
}

fn shade(i: VertexOut) -> vec3<f32> {
    var base = i.colour;
    if (TEXTURES) {
        base = textured(i);
    } else if (i.surface == 1u) {
        // Ground: a faint grid every 10 m so that motion reads in the frames.
        let d = abs(fract(i.world.xy / 10.0 + vec2<f32>(0.5, 0.5)) - vec2<f32>(0.5, 0.5)) * 10.0;
        if (min(d.x, d.y) < 0.15) {
            base = base * 0.82;
        }
    }
    let n = normalize(i.normal);
    let lambert = max(dot(n, cam.to_sun.xyz), 0.0);
    if (SUN) {
        var lit = 1.0;
        if (cam.flags.x == 1u) {
            lit = select(0.0, sunlight(i.world, n), lambert > 0.0);
        }
        return base * (0.38 + 0.72 * lambert * lit);
    }
    return base * (0.45 + 0.55 * lambert);
}

@fragment
fn fs_main(i: VertexOut) -> FragmentOut {
    var out: FragmentOut;
    out.colour = vec4<f32>(shade(i), 1.0);
    out.id = i.id;
    return out;
}

// Multisampled colour (the ids go in their own single-sample pass).
@fragment
fn fs_colour(i: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(shade(i), 1.0);
}

@fragment
fn fs_id(i: VertexOut) -> @location(0) u32 {
    return i.id;
}

struct IdDepthOut {
    @location(0) id: u32,
    // The f32 bits of the depth along the optical axis (m).
    @location(1) depth: u32,
};

// The id and the linear depth: the fragment's distance along the camera's z axis.
@fragment
fn fs_id_depth(i: VertexOut) -> IdDepthOut {
    let axis = cam.world_from_camera[2].xyz;
    let origin = cam.world_from_camera[3].xyz;
    return IdDepthOut(i.id, bitcast<u32>(dot(i.world - origin, axis)));
}

fn sky_colour(pixel: vec2<f32>) -> vec3<f32> {
    let f = cam.intrinsics.x;
    let ray = normalize(vec3<f32>((pixel.x - cam.intrinsics.y) / f, (pixel.y - cam.intrinsics.z) / f, 1.0));
    let d = normalize((cam.world_from_camera * vec4<f32>(ray, 0.0)).xyz);
    if (d.z < 0.0) {
        return vec3<f32>(0.60, 0.63, 0.62);
    }
    let zenith = vec3<f32>(0.28, 0.48, 0.84);
    let horizon = vec3<f32>(0.78, 0.85, 0.92);
    let glow = pow(max(dot(d, cam.to_sun.xyz), 0.0), 48.0);
    return mix(horizon, zenith, sqrt(d.z)) + vec3<f32>(0.5, 0.45, 0.3) * glow;
}

@fragment
fn fs_sky(@builtin(position) pos: vec4<f32>) -> FragmentOut {
    var out: FragmentOut;
    out.colour = vec4<f32>(min(sky_colour(pos.xy), vec3<f32>(1.0)), 1.0);
    out.id = 0u;
    return out;
}

@fragment
fn fs_sky_colour(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(min(sky_colour(pos.xy), vec3<f32>(1.0)), 1.0);
}


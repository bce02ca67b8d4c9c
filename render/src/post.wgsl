// The post pass: each output pixel is traced back through the lens (Brown–Conrady, OpenCV's
// k1, k2, p1, p2) into the rendered pinhole image — colour bilinearly, id at the nearest pixel —
// and the sensor's exposure and noise are applied to the colour.

// Fixed per pipeline: a lens to trace back through, a sensor to apply.
override LENS: bool = false;
override SENSOR: bool = false;

struct Post {
    // f, c_x, c_y of the output image.
    intrinsics: vec4<f32>,
    // Where the output's principal point sits in the rendered image (its c_x, c_y).
    scene_centre: vec4<f32>,
    // k1, k2, p1, p2.
    distortion: vec4<f32>,
    // Exposure gain, read-noise σ (full scale), full well (e⁻, 0: no shot noise).
    sensor: vec4<f32>,
    // Seed (low, high), frame, camera.
    counter: vec4<u32>,
};
@group(0) @binding(0) var<uniform> post: Post;
@group(0) @binding(1) var scene_colour: texture_2d<f32>;
@group(0) @binding(2) var scene_ids: texture_2d<u32>;
@group(0) @binding(3) var linear_sampler: sampler;
// Per output pixel, where its ray lands in the rendered image (px, the bits of an f32 in u32
// textures, which every backend can render to); made once per lens.
@group(0) @binding(4) var lens_map_u: texture_2d<u32>;
@group(0) @binding(5) var lens_map_v: texture_2d<u32>;
// The rendered image's linear depth (f32 bits), when depth is asked for.
@group(0) @binding(6) var scene_depth: texture_2d<u32>;

fn distort(x: vec2<f32>) -> vec2<f32> {
    let k = post.distortion;
    let r2 = dot(x, x);
    let radial = 1.0 + k.x * r2 + k.y * r2 * r2;
    return vec2<f32>(
        x.x * radial + 2.0 * k.z * x.x * x.y + k.w * (r2 + 2.0 * x.x * x.x),
        x.y * radial + k.z * (r2 + 2.0 * x.y * x.y) + 2.0 * k.w * x.x * x.y,
    );
}

// The pinhole point whose distortion is xd: Newton's method from x = xd (Jacobian of distort).
fn undistort(xd: vec2<f32>) -> vec2<f32> {
    let k = post.distortion;
    var x = xd;
    for (var n = 0; n < 6; n = n + 1) {
        let r2 = dot(x, x);
        let radial = 1.0 + k.x * r2 + k.y * r2 * r2;
        let dr = 2.0 * k.x + 4.0 * k.y * r2;
        let j00 = radial + dr * x.x * x.x + 2.0 * k.z * x.y + 6.0 * k.w * x.x;
        let j01 = dr * x.x * x.y + 2.0 * k.z * x.x + 2.0 * k.w * x.y;
        let j10 = j01;
        let j11 = radial + dr * x.y * x.y + 6.0 * k.z * x.y + 2.0 * k.w * x.x;
        let e = distort(x) - xd;
        let det = j00 * j11 - j01 * j10;
        x = x - vec2<f32>(j11 * e.x - j01 * e.y, -j10 * e.x + j00 * e.y) / det;
    }
    return x;
}

// A counter-based 32-bit hash of the seed, frame, camera, pixel and channel.
fn noise_bits(pixel: vec2<u32>, channel: u32) -> u32 {
    var h = post.counter.x ^ (post.counter.y * 0x9e3779b9u);
    h = h ^ (post.counter.z * 0x85ebca6bu) ^ (post.counter.w * 0xc2b2ae35u);
    h = h ^ (pixel.x * 0x27d4eb2fu) ^ (pixel.y * 0x165667b1u) ^ (channel * 0xd3a2646cu);
    h = h ^ (h >> 15u);
    h = h * 0x2c1b3c6du;
    h = h ^ (h >> 12u);
    h = h * 0x297a2d39u;
    h = h ^ (h >> 15u);
    return h;
}

// A standard normal by Irwin–Hall: the sum of the hash's four bytes as uniforms on [0, 1)
// (mean 2, variance 4 (256² − 1)/(12 · 256²)) standardised; its tails end at ±3.46σ.
fn gaussian(pixel: vec2<u32>, channel: u32) -> f32 {
    let h = noise_bits(pixel, channel);
    let sum = f32((h & 255u) + ((h >> 8u) & 255u) + ((h >> 16u) & 255u) + (h >> 24u)) + 2.0;
    return (sum / 256.0 - 2.0) * 1.732064;
}

// The lens map: where output pixel `pos` traces back to in the rendered image.
struct LensMapOut {
    @location(0) u: u32,
    @location(1) v: u32,
};

@fragment
fn fs_lens_map(@builtin(position) pos: vec4<f32>) -> LensMapOut {
    let f = post.intrinsics.x;
    let src = post.scene_centre.xy + f * undistort((pos.xy - post.intrinsics.yz) / f);
    return LensMapOut(bitcast<u32>(src.x), bitcast<u32>(src.y));
}

// Where output pixel `pos` traces back to through the lens map, or none outside the rendered
// image.
fn traced(pos: vec4<f32>) -> vec2<i32> {
    let p = vec2<i32>(pos.xy);
    let src = vec2<f32>(
        bitcast<f32>(textureLoad(lens_map_u, p, 0).r),
        bitcast<f32>(textureLoad(lens_map_v, p, 0).r),
    );
    if (any(src < vec2<f32>(0.0)) || any(src >= vec2<f32>(textureDimensions(scene_ids)))) {
        return vec2<i32>(-1);
    }
    return vec2<i32>(floor(src));
}

// The ids alone through the lens (no colour asked for).
@fragment
fn fs_post_ids(@builtin(position) pos: vec4<f32>) -> @location(0) u32 {
    let src = traced(pos);
    if (src.x < 0) {
        return 0u;
    }
    return textureLoad(scene_ids, src, 0).r;
}

// The linear depth through the lens; +inf (its bits) outside the rendered image.
@fragment
fn fs_post_depth(@builtin(position) pos: vec4<f32>) -> @location(0) u32 {
    let src = traced(pos);
    if (src.x < 0) {
        return 0x7f800000u;
    }
    return textureLoad(scene_depth, src, 0).r;
}

@fragment
fn fs_post(@builtin(position) pos: vec4<f32>) -> FragmentOut {
    let size = vec2<f32>(textureDimensions(scene_colour));
    var out: FragmentOut;
    var c: vec3<f32>;
    if (LENS) {
        let p = vec2<i32>(pos.xy);
        let src = vec2<f32>(
            bitcast<f32>(textureLoad(lens_map_u, p, 0).r),
            bitcast<f32>(textureLoad(lens_map_v, p, 0).r),
        );
        if (any(src < vec2<f32>(0.0)) || any(src >= size)) {
            out.colour = vec4<f32>(0.0, 0.0, 0.0, 1.0);
            out.id = 0u;
            return out;
        }
        c = textureSampleLevel(scene_colour, linear_sampler, src / size, 0.0).rgb;
        out.id = textureLoad(scene_ids, vec2<i32>(floor(src)), 0).r;
    } else {
        let p = vec2<i32>(pos.xy);
        c = textureLoad(scene_colour, p, 0).rgb;
        out.id = textureLoad(scene_ids, p, 0).r;
    }
    if (SENSOR) {
        c = min(c * post.sensor.x, vec3<f32>(1.0));
        let p = vec2<u32>(pos.xy);
        let read_variance = post.sensor.y * post.sensor.y;
        let full_well = post.sensor.z;
        var shot = vec3<f32>(0.0);
        if (full_well > 0.0) {
            shot = c / full_well;
        }
        let sigma = sqrt(vec3<f32>(read_variance) + shot);
        let noise = vec3<f32>(gaussian(p, 0u), gaussian(p, 1u), gaussian(p, 2u));
        c = clamp(c + sigma * noise, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    out.colour = vec4<f32>(c, 1.0);
    return out;
}

// The post pass: each output pixel is traced back through the lens (Brown–Conrady, OpenCV's
// k1, k2, p1, p2) into the rendered pinhole image — colour bilinearly, id at the nearest pixel —
// and the sensor's exposure and noise are applied to the colour.

// A triangle that covers the screen.
@vertex
fn vs_screen(@builtin(vertex_index) k: u32) -> @builtin(position) vec4<f32> {
    let x = f32((k << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(k & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 1.0, 1.0);
}

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
};

struct Post {
    // f, c_x, c_y of the output image; 1 when distortion is on.
    intrinsics: vec4<f32>,
    // Where the output's principal point sits in the rendered image (its c_x, c_y).
    scene_centre: vec4<f32>,
    // k1, k2, p1, p2.
    distortion: vec4<f32>,
    // Exposure gain, read-noise σ (full scale), full well (e⁻, 0: no shot noise), 1 when on.
    sensor: vec4<f32>,
    // Seed (low, high), frame, camera.
    counter: vec4<u32>,
};
@group(0) @binding(0) var<uniform> post: Post;
@group(0) @binding(1) var scene_colour: texture_2d<f32>;
@group(0) @binding(2) var scene_ids: texture_2d<u32>;
@group(0) @binding(3) var linear_sampler: sampler;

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

// A counter-based uniform in (0, 1] from the seed, frame, camera, pixel and channel.
fn noise_uniform(pixel: vec2<u32>, channel: u32) -> f32 {
    var h = post.counter.x ^ (post.counter.y * 0x9e3779b9u);
    h = h ^ (post.counter.z * 0x85ebca6bu) ^ (post.counter.w * 0xc2b2ae35u);
    h = h ^ (pixel.x * 0x27d4eb2fu) ^ (pixel.y * 0x165667b1u) ^ (channel * 0xd3a2646cu);
    h = h ^ (h >> 15u);
    h = h * 0x2c1b3c6du;
    h = h ^ (h >> 12u);
    h = h * 0x297a2d39u;
    h = h ^ (h >> 15u);
    return (f32(h >> 8u) + 1.0) / 16777216.0;
}

fn gaussian(pixel: vec2<u32>, channel: u32) -> f32 {
    // Box–Muller on two independent uniforms.
    let u1 = noise_uniform(pixel, 2u * channel);
    let u2 = noise_uniform(pixel, 2u * channel + 1u);
    return sqrt(-2.0 * log(u1)) * cos(6.2831853 * u2);
}

@fragment
fn fs_post(@builtin(position) pos: vec4<f32>) -> FragmentOut {
    var src = pos.xy - post.intrinsics.yz + post.scene_centre.xy;
    if (post.intrinsics.w == 1.0) {
        let f = post.intrinsics.x;
        let x = undistort((pos.xy - post.intrinsics.yz) / f);
        src = post.scene_centre.xy + f * x;
    }
    let size = vec2<f32>(textureDimensions(scene_colour));
    var out: FragmentOut;
    if (any(src < vec2<f32>(0.0)) || any(src >= size)) {
        out.colour = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        out.id = 0u;
        return out;
    }
    var c = textureSampleLevel(scene_colour, linear_sampler, src / size, 0.0).rgb;
    out.id = textureLoad(scene_ids, vec2<i32>(floor(src)), 0).r;
    if (post.sensor.w == 1.0) {
        c = min(c * post.sensor.x, vec3<f32>(1.0));
        let p = vec2<u32>(pos.xy);
        let full_well = post.sensor.z;
        var noisy = c;
        for (var ch = 0u; ch < 3u; ch = ch + 1u) {
            var variance = post.sensor.y * post.sensor.y;
            if (full_well > 0.0) {
                variance = variance + c[ch] / full_well;
            }
            noisy[ch] = c[ch] + sqrt(variance) * gaussian(p, ch);
        }
        c = clamp(noisy, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    out.colour = vec4<f32>(c, 1.0);
    return out;
}

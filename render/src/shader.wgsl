// Boxes with Lambert shading; writes colour and the per-object id.

struct Camera {
    clip_from_world: mat4x4<f32>,
    to_sun: vec4<f32>,
};
@group(0) @binding(0) var<uniform> cam: Camera;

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
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let c = cos(v.yaw);
    let s = sin(v.yaw);
    let local = v.position * v.half_extents;
    let world = v.centre + vec3<f32>(c * local.x - s * local.y, s * local.x + c * local.y, local.z);
    var out: VertexOut;
    out.clip = cam.clip_from_world * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = vec3<f32>(c * v.normal.x - s * v.normal.y, s * v.normal.x + c * v.normal.y, v.normal.z);
    out.colour = v.colour;
    out.id = v.id;
    out.surface = v.surface;
    return out;
}

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
};

@fragment
fn fs_main(i: VertexOut) -> FragmentOut {
    var base = i.colour;
    if (i.surface == 1u) {
        // Ground: a faint grid every 10 m so that motion reads in the frames.
        let d = abs(fract(i.world.xy / 10.0 + vec2<f32>(0.5, 0.5)) - vec2<f32>(0.5, 0.5)) * 10.0;
        if (min(d.x, d.y) < 0.15) {
            base = base * 0.82;
        }
    }
    let lambert = max(dot(normalize(i.normal), cam.to_sun.xyz), 0.0);
    var out: FragmentOut;
    out.colour = vec4<f32>(base * (0.45 + 0.55 * lambert), 1.0);
    out.id = i.id;
    return out;
}

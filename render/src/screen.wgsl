// Shared by the scene (shader.wgsl) and post (post.wgsl) modules, which are built with this
// file in front of them.

// What the colour-and-id passes write.
struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
};

// A triangle that covers the screen, at the far plane (the sky is drawn after the boxes with it,
// filling only the pixels nothing else covered; the post pass draws every pixel with it).
@vertex
fn vs_screen(@builtin(vertex_index) k: u32) -> @builtin(position) vec4<f32> {
    let x = f32((k << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(k & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 1.0, 1.0);
}

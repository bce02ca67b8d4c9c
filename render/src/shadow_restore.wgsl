// Copies the static casters' shadow depth into the working shadow map, texel for texel, where
// the scissor lets it: built with screen.wgsl in front of it (its full-screen triangle).

// Bound as an unfilterable float texture: GLSL cannot load texels from a depth texture.
@group(0) @binding(0) var static_depth: texture_2d<f32>;

@fragment
fn fs_restore(@builtin(position) p: vec4<f32>) -> @builtin(frag_depth) f32 {
    return textureLoad(static_depth, vec2<i32>(p.xy), 0).r;
}

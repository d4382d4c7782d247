#version 330 core
// A lean replacement for pyrender's mesh.frag (same inputs and uniform names), about
// three times cheaper on llvmpipe: Lambert diffuse with a normalised Blinn-Phong
// highlight, a sky/ground ambient, and one bilinear shadow lookup (4 taps) per
// shadowed directional light instead of pyrender's 36-tap PCF. The light loops run to
// compile-time counts (SCENE_DIRECTIONAL_LIGHTS, SCENE_POINT_LIGHTS, defined by
// sequencer.render.scene from the stage spec): llvmpipe then unrolls them, where loops
// bounded by a uniform cost as much again as the shading itself.
// The stage's floor fades out with distance and toward the horizon (FLOOR_FADE,
// HORIZON_HAZE: see main), written premultiplied so the backdrop shows through.

struct DirectionalLight {
    vec3 color;
    float intensity;
    vec3 direction;
#ifdef DIRECTIONAL_LIGHT_SHADOWS
    sampler2D shadow_map;
    mat4 light_matrix;
#endif
};

struct PointLight {
    vec3 color;
    float intensity;
    float range;
    vec3 position;
};

struct Material {
    vec3 emissive_factor;
#ifdef USE_METALLIC_MATERIAL
    vec4 base_color_factor;
    float metallic_factor;
    float roughness_factor;
#endif
};

uniform Material material;
uniform PointLight point_lights[MAX_POINT_LIGHTS];
uniform int n_point_lights;
uniform DirectionalLight directional_lights[MAX_DIRECTIONAL_LIGHTS];
uniform int n_directional_lights;
uniform vec3 cam_pos;
uniform vec3 ambient_light;

in vec3 frag_position;
#ifdef NORMAL_LOC
in vec3 frag_normal;
#endif
#ifdef COLOR_0_LOC
in vec4 color_multiplier;
#endif

out vec4 frag_color;

const float PI = 3.141592653589793;

#ifdef DIRECTIONAL_LIGHT_SHADOWS
float shadow_calc(mat4 light_matrix, sampler2D shadow_map, float nl)
{
    vec4 p = light_matrix * vec4(frag_position, 1.0);
    vec3 c = p.xyz / p.w * 0.5 + 0.5;
    // outside the map (which is fitted to the dancer, not the stage): nothing casts
    if (c.z > 1.0 || any(lessThan(c.xy, vec2(0.0))) || any(greaterThan(c.xy, vec2(1.0))))
        return 0.0;
    float bias = max(0.0015 * (1.0 - nl), 0.0002);
    float cmp = c.z - bias;
    // texelFetch: no filtering or LOD work, the cheapest lookup on llvmpipe
    ivec2 size = textureSize(shadow_map, 0);
    vec2 st = c.xy * vec2(size) - 0.5;
    vec2 f = fract(st);
    ivec2 i0 = clamp(ivec2(floor(st)), ivec2(0), size - 2);
    float lb = cmp > texelFetch(shadow_map, i0, 0).r ? 1.0 : 0.0;
    float rb = cmp > texelFetch(shadow_map, i0 + ivec2(1, 0), 0).r ? 1.0 : 0.0;
    float lt = cmp > texelFetch(shadow_map, i0 + ivec2(0, 1), 0).r ? 1.0 : 0.0;
    float rt = cmp > texelFetch(shadow_map, i0 + ivec2(1, 1), 0).r ? 1.0 : 0.0;
    return mix(mix(lb, rb, f.x), mix(lt, rt, f.x), f.y);
}
#endif

// the surface's light (linear): Lambert + highlight per light, shadows, ambient
vec3 lit(vec4 base, float rough)
{
#ifdef NORMAL_LOC
    vec3 n = normalize(frag_normal);
#else
    vec3 n = normalize(cross(dFdx(frag_position), dFdy(frag_position)));
#endif
    // matte surfaces (the mat: roughness >= 0.75) skip the highlight and the point lights
    // (fill and rim); the mat is most of the screen
    bool matte = rough >= 0.75;
    vec3 v = normalize(cam_pos - frag_position);
    if (dot(n, v) < 0.0) n = -n;
    float shin = mix(64.0, 6.0, rough);
    float spec_norm = 0.04 * (shin + 8.0) / (8.0 * PI);
    vec3 diff = base.rgb / PI;
    vec3 color = vec3(0.0);

    for (int i = 0; i < SCENE_DIRECTIONAL_LIGHTS; i++) {
        vec3 l = -directional_lights[i].direction;
        float nl = max(dot(n, l), 0.0);
        vec3 h = normalize(l + v);
        float s = matte ? 0.0 : spec_norm * pow(max(dot(n, h), 0.0), shin);
        vec3 res = nl * directional_lights[i].intensity * directional_lights[i].color * (diff + s);
#ifdef DIRECTIONAL_LIGHT_SHADOWS
        res *= 1.0 - shadow_calc(directional_lights[i].light_matrix,
                                 directional_lights[i].shadow_map, nl);
#endif
        color += res;
    }
    for (int i = 0; i < (matte ? 0 : SCENE_POINT_LIGHTS); i++) {
        vec3 dl = point_lights[i].position - frag_position;
        float dist2 = dot(dl, dl);
        vec3 l = dl * inversesqrt(dist2);
        float nl = max(dot(n, l), 0.0);
        color += nl * point_lights[i].intensity / dist2 * point_lights[i].color * diff;
    }
    // sky/ground ambient: lighter from above, darker from below
    color += base.rgb * ambient_light * (matte ? 1.6 : (0.7 + 0.3 * n.y));
#ifdef USE_METALLIC_MATERIAL
    color += material.emissive_factor;
#endif
    return color;
}

void main()
{
    vec4 base = vec4(1.0);
    float rough = 0.6;
#ifdef USE_METALLIC_MATERIAL
    base = material.base_color_factor;
    rough = material.roughness_factor;
#endif
#ifdef COLOR_0_LOC
    base *= color_multiplier;
#endif
    float alpha = base.a;
#ifdef FLOOR_FADE
    // the floor melts into the backdrop: coverage falls from 1 to 0 between two radii
    // about the stage centre (FLOOR_FADE = vec4(centre x, centre z, start, end), from
    // scene_spec.floor_fade; the mat and the dancer lie inside the start), smoothly in
    // 1 / distance, which is how the view's angle below the horizon goes for a camera at
    // a given height: the fade is spread evenly over the rows it covers, not all in its
    // far tail. The output is premultiplied, as the read-back and composite_over take it.
    vec4 fade = FLOOR_FADE;
    float dist = length(frag_position.xz - fade.xy);
    float t = clamp((fade.w / max(dist, 1e-4) - 1.0) / (fade.w / fade.z - 1.0), 0.0, 1.0);
    alpha *= t * t * (3.0 - 2.0 * t);
    // and a haze at the horizon: the stage's coverage also falls to 0 as the view's
    // angle below the horizon does (its sine: HORIZON_HAZE at full), so a low camera,
    // which sees the whole fade squeezed into a few rows, still gets a soft horizon
    // (matte: the stage's material; the dancer is never hazed)
    if (rough >= 0.75) {
        vec3 to_eye = cam_pos - frag_position;
        alpha *= smoothstep(0.0, HORIZON_HAZE, to_eye.y * inversesqrt(dot(to_eye, to_eye)));
    }
#endif
    vec3 color = lit(base, rough);
#ifdef LINEAR_OUTPUT
    // a float render target (EXR): scene-linear, unclamped (sequencer.render.scene)
    frag_color = vec4(max(color, vec3(0.0)) * alpha, alpha);
#else
    // encode with the sRGB curve (IEC 61966-2-1) for the 8-bit target (MP4, PNG), by
    // Taylor's three-square-root fit (within 0.25/255 of the exact curve; no pow)
    color = clamp(color, 0.0, 1.0);
    vec3 s1 = sqrt(color);
    vec3 s2 = sqrt(s1);
    vec3 s3 = sqrt(s2);
    vec3 hi = 0.662002687 * s1 + 0.684122060 * s2 - 0.323583601 * s3 - 0.0225411470 * color;
    frag_color = vec4(mix(color * 12.92, hi, step(vec3(0.0031308), color)) * alpha, alpha);
#endif
}

// The polynomial trigonometry of the hexapod kernel (p_sin, p_cos,
// p_sincos2, p_atan, p_atan2, p_acos), the compensated sums it and the
// kernel use (comp_add, two_sum) and the `one` that hides identities from
// the compiler. Needs the precision prelude of src/backend/gpu/kernel.rs
// (`real`, PIO2_1..3); prepended to shaders/hexapod.wgsl, validated alone by
// naga in kernel.rs's tests, and its functions tested against their Rust
// twins in gpu/helper_tests.rs.

const PI: real = 3.141592653589793;
const TWO_PI: real = 6.283185307179586;

// 1.0, read from the uniform buffer (hides the identity from the compiler)
var<private> one: real;

// ------------------------------------------------------------ trigonometry
// fdlibm's kernels (sin/cos on [−π/4, π/4], atan with its argument
// reduction), accurate to about an ulp in f64 (and in f32).

fn p_sin_kernel(x: real) -> real {
    let z = x * x;
    let r = 8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));
    return x + x * z * (-1.66666666666666324348e-01 + z * r);
}

fn p_cos_kernel(x: real) -> real {
    let z = x * x;
    let r = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    return w + (((1.0 - w) - hz) + z * r);
}

// x = n·π/2 + r, |r| ≤ π/4 (Cody–Waite with the three-part π/2 of the
// prelude, PIO2_1 + PIO2_2 + PIO2_3, whose leading parts have few bits so
// that n·PIO2_i is exact; `one` keeps the compiler from re-associating the
// subtractions into x − n·π/2)
fn p_reduce(x: real) -> vec2<real> {
    let n = round(x * 6.36619772367581382433e-01);
    let r = ((x - n * PIO2_1) * one - n * PIO2_2) * one - n * PIO2_3;
    return vec2<real>(n, r);
}

fn p_quadrant(n: real) -> i32 {
    return i32(n - 4.0 * floor(n * 0.25));
}

fn p_sin(x: real) -> real {
    let nr = p_reduce(x);
    let q = p_quadrant(nr.x);
    let s = p_sin_kernel(nr.y);
    let c = p_cos_kernel(nr.y);
    if q == 0 {
        return s;
    } else if q == 1 {
        return c;
    } else if q == 2 {
        return -s;
    }
    return -c;
}

fn p_cos(x: real) -> real {
    let nr = p_reduce(x);
    let q = p_quadrant(nr.x);
    let s = p_sin_kernel(nr.y);
    let c = p_cos_kernel(nr.y);
    if q == 0 {
        return c;
    } else if q == 1 {
        return -s;
    } else if q == 2 {
        return -c;
    }
    return s;
}

// sin and cos of x as hi + lo pairs: vec4(sin, its lo, cos, its lo), with
// the rounding of the reduced argument and of the kernels' last additions
// kept (to first order). For foot positions, whose f32 rounding (~3e-8 m)
// would otherwise decide ill-conditioned contact events.
fn p_sincos2(x: real) -> vec4<real> {
    let n = round(x * 6.36619772367581382433e-01);
    let q = p_quadrant(n);
    let t1 = x - n * PIO2_1;
    let rr = two_sum(t1, -(n * PIO2_2));
    let r = rr.x;
    let r_lo = rr.y - n * PIO2_3;
    let z = r * r;
    let sr = 8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));
    let stail = r * z * (-1.66666666666666324348e-01 + z * sr);
    let s_hi = r + stail;
    let s_lo = stail - (s_hi * one - r);
    let cr = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let ctail = ((1.0 - w * one) - hz) + z * cr;
    let c_hi = w + ctail;
    let c_lo = ctail - (c_hi * one - w);
    // the argument's low part, to first order
    let sn = vec2<real>(s_hi, s_lo + c_hi * r_lo);
    let cs = vec2<real>(c_hi, c_lo - s_hi * r_lo);
    if q == 0 {
        return vec4<real>(sn, cs);
    } else if q == 1 {
        return vec4<real>(cs, -sn);
    } else if q == 2 {
        return vec4<real>(-sn, -cs);
    }
    return vec4<real>(-cs, sn);
}

fn p_atan(x0: real) -> real {
    let neg = x0 < 0.0;
    var x = abs(x0);
    var hi: real = 0.0;
    var lo: real = 0.0;
    var id = -1;
    if x < 0.4375 {
        id = -1;
    } else if x < 0.6875 {
        id = 0;
        hi = 4.63647609000806093515e-01;
        lo = 2.26987774529616870924e-17;
        x = (2.0 * x - 1.0) / (2.0 + x);
    } else if x < 1.1875 {
        id = 1;
        hi = 7.85398163397448278999e-01;
        lo = 3.06161699786838301793e-17;
        x = (x - 1.0) / (x + 1.0);
    } else if x < 2.4375 {
        id = 2;
        hi = 9.82793723247329054082e-01;
        lo = 1.39033110312309984516e-17;
        x = (x - 1.5) / (1.0 + 1.5 * x);
    } else {
        id = 3;
        hi = 1.57079632679489655800e+00;
        lo = 6.12323399573676603587e-17;
        x = -1.0 / x;
    }
    let z = x * x;
    let w = z * z;
    let s1 = z * (3.33333333333329318027e-01 + w * (1.42857142725034663711e-01 + w * (9.09088713343650656196e-02 + w * (6.66107313738753120669e-02 + w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))));
    let s2 = w * (-1.99999999998764832476e-01 + w * (-1.11111104054623557880e-01 + w * (-7.69187620504482999495e-02 + w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))));
    var r: real;
    if id < 0 {
        r = x - x * (s1 + s2);
    } else {
        r = hi - ((x * (s1 + s2) - lo) - x);
    }
    return select(r, -r, neg);
}

fn p_atan2(y: real, x: real) -> real {
    if x > 0.0 {
        return p_atan(y / x);
    }
    if x < 0.0 {
        let a = p_atan(y / x);
        return select(a - PI, a + PI, y >= 0.0);
    }
    if y > 0.0 {
        return 0.5 * PI;
    }
    if y < 0.0 {
        return -0.5 * PI;
    }
    return 0.0;
}

fn p_acos(x: real) -> real {
    return p_atan2(sqrt((1.0 - x) * (1.0 + x)), x);
}

// ------------------------------------------------------ compensated sums

// (hi, lo) + x as a new (hi, lo) (Fast2Sum; `one` keeps the compensation
// from being folded away)
fn comp_add(hi: real, lo: real, x: real) -> vec2<real> {
    let y = x + lo;
    let t = hi + y;
    return vec2<real>(t, y - (t * one - hi));
}

// a + b as (sum, its rounding error) (TwoSum; `one` as in comp_add)
fn two_sum(a: real, b: real) -> vec2<real> {
    let t = a + b;
    let bb = t * one - a;
    return vec2<real>(t, (a - (t * one - bb)) + (b - bb));
}

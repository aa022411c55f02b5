"""Tungsten's BSDFs that Mitsuba 3 lacks, as Mitsuba plugins: the layered `tungsten_coat` and
`tungsten_plastic`, and `tungsten_oren_nayar` and `tungsten_phong`.

Mitsuba 3 has no layered BSDF (its `principled` clear coat is another model, and loses the sharp
reflection a smooth coat gives), and its `roughplastic` weights the diffuse base by the rough
interface's integrated transmittance, where Tungsten uses the smooth Fresnel term (3 to 6 %
more light at albedo 0.8). These reproduce Tungsten's own models (`src/core/bsdfs/
SmoothCoatBsdf.cpp`, `RoughCoatBsdf.cpp`, `RoughPlasticBsdf.cpp`): the value is Tungsten's
`eval()`; sampling picks the interface with Tungsten's probability F / (F + w (1 - F)) and
combines the lobes by one-sample MIS, which changes only the noise. Both run in every variant
(Dr.Jit traces them in the vectorised ones).

Coat: a dielectric interface of index `ior` over any substrate BSDF, no inter-reflection inside
the layer. Light refracts in (the direction "compressed" by 1/ior), is absorbed on its way down
and up (exp(-sigma_a * thickness * (1/cos_in + 1/cos_out)), cosines inside the layer), scatters
off the substrate and refracts out, each crossing weighted by 1 - Fresnel. The interface reflects
as a mirror (`smooth_coat`) or as Tungsten's rough dielectric reflection (`rough_coat`).
Tungsten's rough coat weights its substrate samples by a further cos_i / cos_i_inside
(RoughCoatBsdf::sample) that its `eval()` lacks; this follows `eval()`.

Plastic: the interface's reflection (a mirror for `plastic`, rough for `rough_plastic`) plus a
Lambertian base seen through the smooth interface, (1 - F_i)(1 - F_o) / ior^2 * albedo / (1 - albedo * F_dr) / pi * cos_o, with F_dr the
interface's cosine-weighted internal reflectance, and the absorption (outside cosines).

Oren-Nayar and Phong are Tungsten's closed forms (OrenNayarBsdf.cpp with its inter-reflection
term, PhongBsdf.cpp: a diffuse share plus a normalised cos^n lobe about the mirror direction);
Mitsuba 3 has neither (as Lambert and a Beckmann blend they were 5 % and 2 % brighter).

Scene dictionaries (sigma_a already multiplied by the thickness):
  {"type": "tungsten_coat", "substrate": <bsdf>, "ior": x, "sigma_a": [r, g, b]
   [, "distribution": "beckmann"|"ggx", "alpha": a]}
  {"type": "tungsten_plastic", "albedo": <texture>, "ior": x, "sigma_a": [r, g, b]
   [, "distribution": "beckmann"|"ggx", "alpha": a]}
  {"type": "tungsten_oren_nayar", "albedo": <texture>, "roughness": r}
  {"type": "tungsten_phong", "albedo": <texture>, "exponent": n, "diffuse_ratio": d}
"""

import drjit as dr
import mitsuba as mi


def fresnel_in(cos_outside, ior):
    """Fresnel reflectance entering a dielectric of index `ior`, and the cosine inside."""
    reflectance, cos_inside, _, _ = mi.fresnel(cos_outside, mi.Float(ior))
    return reflectance, dr.abs(cos_inside)


def diffuse_internal_reflectance(ior, steps=100000):
    """Tungsten's F_dr: the internal Fresnel reflectance averaged over a cosine-weighted
    hemisphere (trapezoids uniform in cos^2, as its computeDiffuseFresnel)."""
    import numpy as np

    cos = np.sqrt(np.linspace(0.0, 1.0, steps + 1))
    sin_t2 = ior * ior * (1.0 - cos * cos)
    cos_t = np.sqrt(np.clip(1.0 - sin_t2, 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        rs = (ior * cos - cos_t) / (ior * cos + cos_t)
        rp = (ior * cos_t - cos) / (ior * cos_t + cos)
    f = np.where(sin_t2 > 1.0, 1.0, 0.5 * (rs * rs + rp * rp))
    return float(np.sum(f[1:] + f[:-1]) * 0.5 / steps)


def safe_rcp(x):
    """1/x for a cosine that may be 0 where its result is masked off (the scalar variants
    compute with Python floats, which raise on division by zero)."""
    return dr.rcp(dr.maximum(x, 1e-12))


def absorption(sigma_a, cos_a, cos_b):
    return dr.exp(sigma_a * -(safe_rcp(cos_a) + safe_rcp(cos_b)))


class RoughInterface:
    """Tungsten's rough dielectric reflection (RoughDielectricBsdf, reflection only)."""

    def __init__(self, props, ior):
        kind = mi.MicrofacetType.GGX if props["distribution"] == "ggx" else mi.MicrofacetType.Beckmann
        self.microfacet = mi.MicrofacetDistribution(kind, props["alpha"], True)
        self.ior = ior

    def eval_pdf(self, wi, wo, active):
        m = dr.normalize(wi + wo)
        fresnel, _, _, _ = mi.fresnel(dr.dot(wi, m), mi.Float(self.ior))
        value = fresnel * self.microfacet.eval(m) * self.microfacet.G(wi, wo, m) * safe_rcp(4.0 * wi.z)
        pdf = self.microfacet.pdf(wi, m) * safe_rcp(4.0 * dr.abs(dr.dot(wo, m)))
        return dr.select(active, value, 0.0), dr.select(active, pdf, 0.0)

    def sample(self, wi, sample2):
        m, _ = self.microfacet.sample(wi, sample2)
        return mi.reflect(wi, m)


class LayeredBsdf(mi.BSDF):
    """What both models share: an interface chosen with Tungsten's probability, the rest of
    the light through the interface (`_base_eval_pdf`, `_base_sample`, in subclasses)."""

    def __init__(self, props, base_flags, base_weight):
        mi.BSDF.__init__(self, props)
        self.ior = props.get("ior", 1.5)
        self.sigma_a = mi.Color3f(props.get("sigma_a", [0.0, 0.0, 0.0]))
        # Tungsten's _avgTransmittance (times the plastic's mean albedo), which sets how often
        # the interface is sampled.
        self.base_weight = base_weight * dr.exp(-2.0 * dr.mean(self.sigma_a))
        self.interface = RoughInterface(props, self.ior) if props.has_property("distribution") else None
        interface = mi.BSDFFlags.DeltaReflection if self.interface is None else mi.BSDFFlags.GlossyReflection
        self.m_components = [interface | mi.BSDFFlags.FrontSide, base_flags | mi.BSDFFlags.FrontSide]
        self.m_flags = self.m_components[0] | self.m_components[1]

    def _interface_probability(self, fresnel):
        return fresnel * safe_rcp(fresnel + self.base_weight * (1.0 - fresnel))

    def _eval_pdf(self, ctx, si, wo, active):
        """Value (cosine included) and pdf of the non-delta lobes, both sides above the surface."""
        active = active & (si.wi.z > 0.0) & (wo.z > 0.0)
        fresnel, cos_ti = fresnel_in(si.wi.z, self.ior)
        choose_interface = self._interface_probability(fresnel)
        value, pdf = self._base_eval_pdf(ctx, si, wo, fresnel, cos_ti, active)
        pdf = pdf * (1.0 - choose_interface)
        if self.interface is not None:
            interface_value, interface_pdf = self.interface.eval_pdf(si.wi, wo, active)
            value = value + interface_value
            pdf = pdf + interface_pdf * choose_interface
        return mi.Color3f(value), pdf

    def sample(self, ctx, si, sample1, sample2, active):
        active = active & (si.wi.z > 0.0)
        fresnel, cos_ti = fresnel_in(si.wi.z, self.ior)
        choose_interface = self._interface_probability(fresnel)
        interface = sample1 < choose_interface
        # Not `~interface`: in the scalar variants a mask is a Python bool, and ~True is -2.
        through = sample1 >= choose_interface
        rescaled = dr.clip((sample1 - choose_interface) * safe_rcp(1.0 - choose_interface), 0.0, 0.99999994)
        base = self._base_sample(ctx, si, rescaled, sample2, fresnel, cos_ti, active & through)
        bs = mi.BSDFSample3f()
        bs.eta = 1.0
        if self.interface is None:
            bs.wo = dr.select(interface, mi.reflect(si.wi), base.wo)
            weight = dr.select(interface, fresnel * safe_rcp(choose_interface), base.weight * safe_rcp(1.0 - choose_interface))
            bs.pdf = dr.select(interface, choose_interface, base.pdf * (1.0 - choose_interface))
            bs.sampled_type = dr.select(interface, mi.UInt32(+mi.BSDFFlags.DeltaReflection), base.sampled_type)
            valid = active & (interface | base.valid)
        else:
            wo = dr.select(interface, self.interface.sample(si.wi, sample2), base.wo)
            value, pdf = self._eval_pdf(ctx, si, wo, active)
            # A delta base lobe has no density to combine with: its own weight holds.
            alone = through & base.delta
            weight = dr.select(alone, base.weight * safe_rcp(1.0 - choose_interface), value * safe_rcp(pdf))
            bs.wo = wo
            bs.pdf = dr.select(alone, base.pdf * (1.0 - choose_interface), pdf)
            bs.sampled_type = dr.select(interface, mi.UInt32(+mi.BSDFFlags.GlossyReflection), base.sampled_type)
            valid = active & dr.select(interface, wo.z > 0.0, base.valid) & (bs.pdf > 0.0)
        bs.sampled_component = dr.select(interface, mi.UInt32(0), mi.UInt32(1))
        bs.pdf = dr.select(valid, bs.pdf, 0.0)
        return bs, dr.select(valid, mi.Color3f(weight), 0.0)

    def eval(self, ctx, si, wo, active):
        return self._eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active):
        return self._eval_pdf(ctx, si, wo, active)[1]

    def eval_pdf(self, ctx, si, wo, active):
        return self._eval_pdf(ctx, si, wo, active)

    def traverse(self, callback):
        pass


class BaseSample:
    """A sample of the light through the interface: direction outside, weight (value / pdf of
    the base's own choice, Fresnel and absorption included), that pdf, and its lobe."""

    def __init__(self, wo, weight, pdf, sampled_type, valid):
        self.wo, self.weight, self.pdf, self.sampled_type, self.valid = wo, weight, pdf, sampled_type, valid
        self.delta = mi.has_flag(sampled_type, mi.BSDFFlags.Delta)


class TungstenCoat(LayeredBsdf):
    def __init__(self, props):
        substrate = props["substrate"]
        LayeredBsdf.__init__(self, props, substrate.flags(), 1.0)
        self.substrate = substrate

    def _inside(self, v, cos_inside):
        """A direction outside the layer, refracted into it (Tungsten's warped query)."""
        return mi.Vector3f(v.x / self.ior, v.y / self.ior, cos_inside)

    def _base_eval_pdf(self, ctx, si, wo, fresnel_i, cos_ti, active):
        fresnel_o, cos_to = fresnel_in(wo.z, self.ior)
        inner = mi.SurfaceInteraction3f(si)
        inner.wi = self._inside(si.wi, cos_ti)
        value, pdf = self.substrate.eval_pdf(ctx, inner, self._inside(wo, cos_to), active)
        jacobian = wo.z * safe_rcp(self.ior * self.ior * cos_to)
        value = value * jacobian * (1.0 - fresnel_i) * (1.0 - fresnel_o) * absorption(self.sigma_a, cos_ti, cos_to)
        valid = active & (fresnel_i < 1.0) & (fresnel_o < 1.0)
        return dr.select(valid, value, 0.0), dr.select(valid, pdf * jacobian, 0.0)

    def _base_sample(self, ctx, si, sample1, sample2, fresnel_i, cos_ti, active):
        inner = mi.SurfaceInteraction3f(si)
        inner.wi = self._inside(si.wi, cos_ti)
        sub, weight = self.substrate.sample(ctx, inner, sample1, sample2, active)
        # Out of the layer: the Fresnel term from inside, and the cosine outside.
        fresnel_o, cos_out, _, _ = mi.fresnel(-sub.wo.z, mi.Float(self.ior))
        wo = mi.Vector3f(sub.wo.x * self.ior, sub.wo.y * self.ior, dr.abs(cos_out))
        weight = weight * (1.0 - fresnel_i) * (1.0 - fresnel_o) * absorption(self.sigma_a, cos_ti, sub.wo.z)
        pdf = sub.pdf * wo.z * safe_rcp(self.ior * self.ior * sub.wo.z)
        valid = (sub.wo.z > 0.0) & (fresnel_o < 1.0) & (sub.pdf > 0.0)
        return BaseSample(wo, weight, pdf, sub.sampled_type, valid)

    def eval_diffuse_reflectance(self, si, active):
        """The albedo buffer shows the substrate's."""
        return self.substrate.eval_diffuse_reflectance(si, active)

    def to_string(self):
        return f"TungstenCoat[ior={self.ior}, substrate={self.substrate}]"


class TungstenPlastic(LayeredBsdf):
    def __init__(self, props):
        albedo = props.get_texture("albedo")
        LayeredBsdf.__init__(self, props, mi.BSDFFlags.DiffuseReflection, dr.mean(albedo.mean()))
        self.albedo = albedo
        self.internal_reflectance = diffuse_internal_reflectance(self.ior)

    def _diffuse(self, si, wo, fresnel_i, active):
        """The base's value over the cosine-hemisphere pdf (Tungsten's sample weight)."""
        fresnel_o, _ = fresnel_in(wo.z, self.ior)
        albedo = self.albedo.eval(si, active)
        base = albedo * dr.rcp(1.0 - albedo * self.internal_reflectance)
        return base * (1.0 - fresnel_i) * (1.0 - fresnel_o) / (self.ior * self.ior) * absorption(self.sigma_a, wo.z, si.wi.z)

    def _base_eval_pdf(self, ctx, si, wo, fresnel_i, cos_ti, active):
        pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
        return dr.select(active, self._diffuse(si, wo, fresnel_i, active) * pdf, 0.0), dr.select(active, pdf, 0.0)

    def _base_sample(self, ctx, si, sample1, sample2, fresnel_i, cos_ti, active):
        wo = mi.warp.square_to_cosine_hemisphere(sample2)
        pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
        weight = self._diffuse(si, wo, fresnel_i, active)
        return BaseSample(wo, weight, pdf, mi.UInt32(+mi.BSDFFlags.DiffuseReflection), active & (wo.z > 0.0))

    def eval_diffuse_reflectance(self, si, active):
        return self.albedo.eval(si, active)

    def to_string(self):
        return f"TungstenPlastic[ior={self.ior}, rough={self.interface is not None}]"


class CosineSampled(mi.BSDF):
    """A reflection-only BSDF that samples the cosine hemisphere and says its value in
    `_value(si, wo)` (cosine included); subclasses may mix in a lobe of their own."""

    def __init__(self, props, flags):
        mi.BSDF.__init__(self, props)
        self.albedo = props.get_texture("albedo")
        self.m_components = [flags | mi.BSDFFlags.FrontSide]
        self.m_flags = self.m_components[0]

    def _lobe_pdf(self, si, wo):
        return mi.warp.square_to_cosine_hemisphere_pdf(wo)

    def _lobe_sample(self, si, sample1, sample2):
        return mi.warp.square_to_cosine_hemisphere(sample2)

    def sample(self, ctx, si, sample1, sample2, active):
        active = active & (si.wi.z > 0.0)
        bs = mi.BSDFSample3f()
        bs.wo = self._lobe_sample(si, sample1, sample2)
        bs.pdf = self._lobe_pdf(si, bs.wo)
        bs.eta = 1.0
        bs.sampled_type = mi.UInt32(+self.m_components[0])
        bs.sampled_component = mi.UInt32(0)
        valid = active & (bs.wo.z > 0.0) & (bs.pdf > 0.0)
        bs.pdf = dr.select(valid, bs.pdf, 0.0)
        return bs, dr.select(valid, self._value(si, bs.wo, valid) * safe_rcp(bs.pdf), 0.0)

    def eval(self, ctx, si, wo, active):
        active = active & (si.wi.z > 0.0) & (wo.z > 0.0)
        return dr.select(active, self._value(si, wo, active), 0.0)

    def pdf(self, ctx, si, wo, active):
        active = active & (si.wi.z > 0.0) & (wo.z > 0.0)
        return dr.select(active, self._lobe_pdf(si, wo), 0.0)

    def eval_pdf(self, ctx, si, wo, active):
        return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

    def eval_diffuse_reflectance(self, si, active):
        return self.albedo.eval(si, active)

    def traverse(self, callback):
        pass


class TungstenOrenNayar(CosineSampled):
    def __init__(self, props):
        CosineSampled.__init__(self, props, mi.BSDFFlags.DiffuseReflection)
        sigma = props.get("roughness", 1.0) / 2.0**0.5
        self.sigma2 = sigma * sigma

    def _value(self, si, wo, active):
        wi = si.wi
        theta_r = dr.acos(dr.clip(wo.z, -1.0, 1.0))
        theta_i = dr.acos(dr.clip(wi.z, -1.0, 1.0))
        alpha = dr.maximum(theta_r, theta_i)
        beta = dr.minimum(theta_r, theta_i)
        denominator = (wi.x * wi.x + wi.y * wi.y) * (wo.x * wo.x + wo.y * wo.y)
        cos_phi = dr.select(denominator > 0.0, (wi.x * wo.x + wi.y * wo.y) * dr.rsqrt(dr.maximum(denominator, 1e-30)), 1.0)
        s2 = self.sigma2
        c1 = 1.0 - 0.5 * s2 / (s2 + 0.33)
        c2 = 0.45 * s2 / (s2 + 0.09)
        two_over_pi = 2.0 / dr.pi
        c2 = c2 * dr.select(cos_phi >= 0.0, dr.sin(alpha), dr.sin(alpha) - (two_over_pi * beta) ** 3)
        c3 = 0.125 * (s2 / (s2 + 0.09)) * ((4.0 / (dr.pi * dr.pi)) * alpha * beta) ** 2
        fr1 = c1 + cos_phi * c2 * dr.tan(beta) + (1.0 - dr.abs(cos_phi)) * c3 * dr.tan(0.5 * (alpha + beta))
        fr2 = 0.17 * s2 / (s2 + 0.13) * (1.0 - cos_phi * (two_over_pi * beta) ** 2)
        albedo = self.albedo.eval(si, active)
        return (albedo * fr1 + albedo * albedo * fr2) * wo.z / dr.pi

    def to_string(self):
        return f"TungstenOrenNayar[sigma^2={self.sigma2}]"


class TungstenPhong(CosineSampled):
    def __init__(self, props):
        CosineSampled.__init__(self, props, mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection)
        self.exponent = props.get("exponent", 64.0)
        self.diffuse_ratio = props.get("diffuse_ratio", 0.2)

    def _cos_mirror(self, si, wo):
        return dr.dot(mi.Vector3f(-si.wi.x, -si.wi.y, si.wi.z), wo)

    def _value(self, si, wo, active):
        lobe = dr.power(dr.maximum(self._cos_mirror(si, wo), 0.0), self.exponent) * (self.exponent + 2.0) / (2.0 * dr.pi)
        return self.albedo.eval(si, active) * wo.z * (self.diffuse_ratio / dr.pi + lobe * (1.0 - self.diffuse_ratio))

    def _lobe_pdf(self, si, wo):
        glossy = dr.power(dr.maximum(self._cos_mirror(si, wo), 0.0), self.exponent) * (self.exponent + 1.0) / (2.0 * dr.pi)
        diffuse = mi.warp.square_to_cosine_hemisphere_pdf(wo)
        return self.diffuse_ratio * diffuse + (1.0 - self.diffuse_ratio) * glossy

    def _lobe_sample(self, si, sample1, sample2):
        """Tungsten's choice: the cos^n lobe about the mirror direction with probability
        1 - diffuse_ratio, else the cosine hemisphere."""
        cos_theta = dr.power(sample2.y, 1.0 / (self.exponent + 1.0))
        sin_theta = dr.safe_sqrt(1.0 - cos_theta * cos_theta)
        phi = 2.0 * dr.pi * sample2.x
        local = mi.Vector3f(dr.cos(phi) * sin_theta, dr.sin(phi) * sin_theta, cos_theta)
        glossy = mi.Frame3f(mi.Vector3f(-si.wi.x, -si.wi.y, si.wi.z)).to_world(local)
        diffuse = mi.warp.square_to_cosine_hemisphere(sample2)
        return dr.select(sample1 < 1.0 - self.diffuse_ratio, glossy, diffuse)

    def to_string(self):
        return f"TungstenPhong[exponent={self.exponent}, diffuse_ratio={self.diffuse_ratio}]"


def register():
    mi.register_bsdf("tungsten_coat", lambda props: TungstenCoat(props))
    mi.register_bsdf("tungsten_plastic", lambda props: TungstenPlastic(props))
    mi.register_bsdf("tungsten_oren_nayar", lambda props: TungstenOrenNayar(props))
    mi.register_bsdf("tungsten_phong", lambda props: TungstenPhong(props))

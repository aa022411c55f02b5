"""Tungsten's layered BSDFs as Mitsuba 3 plugins: `tungsten_coat` and `tungsten_plastic`.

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

Scene dictionaries (sigma_a already multiplied by the thickness):
  {"type": "tungsten_coat", "substrate": <bsdf>, "ior": x, "sigma_a": [r, g, b]
   [, "distribution": "beckmann"|"ggx", "alpha": a]}
  {"type": "tungsten_plastic", "albedo": <texture>, "ior": x, "sigma_a": [r, g, b]
   [, "distribution": "beckmann"|"ggx", "alpha": a]}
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


def register():
    mi.register_bsdf("tungsten_coat", lambda props: TungstenCoat(props))
    mi.register_bsdf("tungsten_plastic", lambda props: TungstenPlastic(props))

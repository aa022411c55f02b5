"""Tungsten's `diffuse_transmission` BSDF as a Mitsuba 3 plugin, `tungsten_difftrans`.

Mitsuba 3 has no diffuse transmission. Tungsten's (`DiffuseTransmissionBsdf.cpp`) reflects and
transmits Lambertianly with half the albedo each, from either side:
f(wi, wo) = albedo · ½ / π, cosine-weighted on both hemispheres. It is sampled as Tungsten
samples it: a cosine-weighted direction, on the far side with probability ½.

`register(mi, dr)` registers it; the worker calls it once the variant is set.
"""


def register(mi, dr):
    class DiffuseTransmission(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.albedo = props.get_texture("albedo")
            sides = mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            reflection = mi.BSDFFlags.DiffuseReflection | sides
            transmission = mi.BSDFFlags.DiffuseTransmission | sides
            self.m_components = [reflection, transmission]
            self.m_flags = reflection | transmission

        def traverse(self, callback):
            callback.put_object("albedo", self.albedo, mi.ParamFlags.Differentiable)

        def probability_of_transmission(self, ctx):
            """Of sampling the far side: ½, or 0 or 1 when the context asks for one lobe only;
            None when it asks for neither."""
            reflect = ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 0)
            transmit = ctx.is_enabled(mi.BSDFFlags.DiffuseTransmission, 1)
            if not (reflect or transmit):
                return None
            if reflect and transmit:
                return 0.5
            return 1.0 if transmit else 0.0

        def sample(self, ctx, si, sample1, sample2, active=True):
            p_transmit = self.probability_of_transmission(ctx)
            if p_transmit is None:
                return dr.zeros(mi.BSDFSample3f), mi.Spectrum(0.0)
            transmit = sample1 < p_transmit
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            # The same side as wi, or the far side when transmitting.
            side = dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -1.0, 1.0) * dr.select(transmit, -1.0, 1.0)
            wo = mi.Vector3f(wo.x, wo.y, wo.z * side)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = wo
            bs.pdf = dr.select(transmit, p_transmit, 1.0 - p_transmit) * mi.warp.square_to_cosine_hemisphere_pdf(
                mi.Vector3f(wo.x, wo.y, dr.abs(wo.z))
            )
            bs.eta = 1.0
            bs.sampled_type = dr.select(
                transmit, mi.UInt32(+mi.BSDFFlags.DiffuseTransmission), mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            )
            bs.sampled_component = dr.select(transmit, mi.UInt32(1), mi.UInt32(0))
            # eval / pdf: albedo · ½ over the probability of the side chosen.
            weight = self.albedo.eval(si, active) * 0.5 / dr.select(transmit, p_transmit, 1.0 - p_transmit)
            return bs, dr.select(active & (bs.pdf > 0), weight, 0.0)

        def eval(self, ctx, si, wo, active=True):
            transmitted = mi.Frame3f.cos_theta(si.wi) * mi.Frame3f.cos_theta(wo) < 0
            enabled = dr.select(
                transmitted,
                ctx.is_enabled(mi.BSDFFlags.DiffuseTransmission, 1),
                ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 0),
            )
            value = self.albedo.eval(si, active) * (0.5 * dr.inv_pi) * dr.abs(mi.Frame3f.cos_theta(wo))
            return dr.select(active & enabled, value, 0.0)

        def pdf(self, ctx, si, wo, active=True):
            p_transmit = self.probability_of_transmission(ctx)
            if p_transmit is None:
                return mi.Float(0.0)
            transmitted = mi.Frame3f.cos_theta(si.wi) * mi.Frame3f.cos_theta(wo) < 0
            p_side = dr.select(transmitted, p_transmit, 1.0 - p_transmit)
            return dr.select(active, p_side * dr.abs(mi.Frame3f.cos_theta(wo)) * dr.inv_pi, 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def eval_diffuse_reflectance(self, si, active=True):
            return self.albedo.eval(si, active) * 0.5

        def to_string(self):
            return f"TungstenDiffuseTransmission[albedo={self.albedo}]"

    mi.register_bsdf("tungsten_difftrans", lambda props: DiffuseTransmission(props))

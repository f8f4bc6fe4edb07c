//! Mean fully developed deceleration (ECE R13-H Annex 3, R13 Annex 4):
//! MFDD = (v_b² − v_e²) / (25.92 · (s_e − s_b)), v in km/h, s in m, v_b = 0.8·v0, v_e = 0.1·v0.

use super::StopContext;
use crate::units::mps_to_kmh;

/// The stop's MFDD, m/s²; `None`, with a note, when the speed does not fall to v_b and then v_e or
/// no distance is travelled between them.
pub fn compute(ctx: &mut StopContext) -> Option<f64> {
    let (from, to) = (ctx.cfg.mfdd_from, ctx.cfg.mfdd_to);
    let v_b = from * ctx.stop.v0_mps;
    let v_e = to * ctx.stop.v0_mps;
    let time = &ctx.run.time_s;
    let Some(t_b) = ctx.reference.fall_time(time, v_b, ctx.stop.t0_s, ctx.cfg) else {
        ctx.note(
            "mfdd_mps2",
            format!(
                "the speed never fell to {from}·v0 = {:.2} km/h",
                mps_to_kmh(v_b)
            ),
        );
        return None;
    };
    let Some(t_e) = ctx.reference.fall_time(time, v_e, t_b, ctx.cfg) else {
        ctx.note(
            "mfdd_mps2",
            format!(
                "the speed never fell to {to}·v0 = {:.2} km/h (stop cut off?)",
                mps_to_kmh(v_e)
            ),
        );
        return None;
    };
    let ds = ctx.distance_since_onset(t_e) - ctx.distance_since_onset(t_b);
    if ds <= 0.0 {
        ctx.note("mfdd_mps2", "no distance travelled between v_b and v_e");
        return None;
    }
    let (vb_kmh, ve_kmh) = (mps_to_kmh(v_b), mps_to_kmh(v_e));
    Some((vb_kmh * vb_kmh - ve_kmh * ve_kmh) / (25.92 * ds))
}

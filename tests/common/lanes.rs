//! The vectorised microlens step checked against the per-sample one, lane by lane.
use plenosim::camera::raygen::{CameraRay, SampleLoss, STATUS_MISSED_MLA, STATUS_MLA_TIR};
use plenosim::optics::batch::f64x::Block;
use plenosim::optics::batch::{ALIVE, BLOCK};

/// Lane `l` of a block step (`block`, `weight`) against the per-sample result `want`, bit for
/// bit: the ray and weight where the sample passed, the status of its loss where it did not.
/// `tag` names the case in a failure.
pub fn assert_lane_is(
    block: &Block,
    weight: &[f64; BLOCK],
    l: usize,
    want: &Result<CameraRay, SampleLoss>,
    tag: &str,
) {
    match want {
        Ok(cr) => {
            assert_eq!(block.status[l], ALIVE, "{tag}");
            let got = [
                block.ox[l],
                block.oy[l],
                block.oz[l],
                block.dx[l],
                block.dy[l],
                block.dz[l],
                weight[l],
            ];
            let want = [
                cr.ray.origin.x,
                cr.ray.origin.y,
                cr.ray.origin.z,
                cr.ray.direction.x,
                cr.ray.direction.y,
                cr.ray.direction.z,
                cr.weight,
            ];
            for (g, w) in got.iter().zip(want) {
                assert_eq!(g.to_bits(), w.to_bits(), "{tag}: {got:?} vs {want:?}");
            }
        }
        Err(loss) => {
            let code = match loss {
                SampleLoss::MlaTir => STATUS_MLA_TIR,
                _ => STATUS_MISSED_MLA,
            };
            assert_eq!(block.status[l], code, "{tag}: {loss:?}");
        }
    }
}

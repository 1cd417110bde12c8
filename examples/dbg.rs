use plenosim::optics::file::load_lens;
use plenosim::optics::paraxial::{paraxial_image_z, Conjugate, FirstOrder};
fn main() {
    let lens = load_lens(std::path::Path::new(
        "lenses/olympus-zuiko-auto-zoom-85-250mm-f5.toml",
    ))
    .unwrap();
    for k in 0..34 {
        let p = k as f64 * 0.5;
        let st = lens.state(p, None).unwrap();
        match FirstOrder::compute(&st, Conjugate::Infinity) {
            Ok(fo) => {
                let zo = fo.h_scene_z_mm - 500.0;
                let zi = paraxial_image_z(&st, zo).map(|x| x.0 - st.image_plane_z_mm());
                println!(
                    "p {p}: efl {:.3} hscene_z {:.3} image err {:?}",
                    fo.efl_mm, fo.h_scene_z_mm, zi
                )
            }
            Err(e) => println!("p {p}: {e}"),
        }
    }
}

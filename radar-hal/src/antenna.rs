//! The IWR1843BOOST antenna array, in the radar frame (x right, y forward along boresight, z up).
//!
//! RX antennas sit on a line at spacing d; TX1 and TX3 (indices 0 and 2) sit 4d apart on the same line, so
//! their chirps form an 8-element virtual azimuth array at spacing d; TX2 (index 1) sits 2d from TX1 and d
//! higher, giving a 4-element elevated row above virtual elements 2 to 5 (TI, xWR18xx EVM user guide).
//! The spacing is λ/2 at 77 GHz, the band the board's antennas are laid out for; the physics that uses it
//! takes the wavelength from the configuration, so at 79 GHz the electrical spacing is slightly over λ/2.

use crate::SPEED_OF_LIGHT_MPS;

/// Element spacing d, m: λ/2 at 77 GHz.
pub const ELEMENT_SPACING_M: f64 = SPEED_OF_LIGHT_MPS / 77e9 / 2.0;

/// Position of TX antenna `tx` (0-based) in units of d, as (x, z).
///
/// # Panics
///
/// If `tx` is not 0, 1 or 2.
#[expect(
    clippy::panic,
    reason = "a documented contract on a chip constant: the pipeline and the simulator check every TX index of a configuration against the array first"
)]
pub fn tx_position_d(tx: u8) -> (f64, f64) {
    match tx {
        0 => (0.0, 0.0),
        1 => (2.0, 1.0),
        2 => (4.0, 0.0),
        _ => panic!("the IWR1843 has TX antennas 0 to 2, not {tx}"),
    }
}

/// Position of RX antenna `rx` (0-based) in units of d, as (x, z).
///
/// # Panics
///
/// If `rx` is not 0 to 3.
pub fn rx_position_d(rx: u8) -> (f64, f64) {
    assert!(rx < 4, "the IWR1843 has RX antennas 0 to 3, not {rx}");
    (f64::from(rx), 0.0)
}

/// Position of the virtual element formed by `tx` and `rx`, in units of d, as (x, z): the sum of both
/// positions (far-field two-way path).
pub fn virtual_position_d(tx: u8, rx: u8) -> (f64, f64) {
    let (tx_x, tx_z) = tx_position_d(tx);
    let (rx_x, rx_z) = rx_position_d(rx);
    (tx_x + rx_x, tx_z + rx_z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tx1_and_tx3_form_an_eight_element_azimuth_row() {
        let mut xs: Vec<f64> = [0u8, 2]
            .iter()
            .flat_map(|&tx| (0..4).map(move |rx| virtual_position_d(tx, rx).0))
            .collect();
        xs.sort_by(f64::total_cmp);
        assert_eq!(xs, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(virtual_position_d(1, 0), (2.0, 1.0));
    }
}

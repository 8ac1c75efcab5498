//! `Params::check` names every bad field; `Knn` and `Distance` helpers.

use bid::{Distance, Error, Knn, Params};

#[test]
fn defaults_are_the_documented_ones() {
    let p = Params::default();
    assert_eq!(
        (p.decay, p.s, p.gamma, p.bins, p.window, p.sigma),
        (0.9, 1.0, 0.9, 12, 4, 0.5)
    );
    assert_eq!(p.bounds, [[0.0, 0.0], [512.0, 512.0]]);
    assert_eq!(
        (p.distance, p.normalize_weights, p.knn),
        (Distance::Euclidean, false, Knn::All)
    );
    let v = p.check().unwrap();
    assert_eq!(v.grid(), tvd::Grid::pusht(12).unwrap());
    assert_eq!(v.params(), &p);
}

#[test]
fn every_bad_field_gets_its_own_error() {
    let d = Params::default;
    let cases: Vec<(Params, Error, &str)> = vec![
        (
            Params { decay: 0.0, ..d() },
            Error::InvalidDecay(0.0),
            "decay",
        ),
        (
            Params { decay: 1.5, ..d() },
            Error::InvalidDecay(1.5),
            "decay",
        ),
        (
            Params { s: -1.0, ..d() },
            Error::InvalidS(-1.0),
            "s (TVD sharpness)",
        ),
        (
            Params { gamma: 0.0, ..d() },
            Error::Tvd(tvd::Error::InvalidGamma(0.0)),
            "gamma",
        ),
        (
            Params { bins: 0, ..d() },
            Error::Tvd(tvd::Error::InvalidBins(0)),
            "bins",
        ),
        (
            Params {
                bins: 100_000,
                ..d()
            },
            Error::Tvd(tvd::Error::TooManyBins {
                bins: 100_000,
                max: tvd::MAX_BINS,
            }),
            "bins",
        ),
        (
            Params {
                bounds: [[0.0, 9.0], [512.0, 3.0]],
                ..d()
            },
            Error::Tvd(tvd::Error::InvalidBounds {
                axis: 1,
                lo: 9.0,
                hi: 3.0,
            }),
            "bounds",
        ),
        (
            Params { window: 0, ..d() },
            Error::Tvd(tvd::Error::InvalidWindow(0)),
            "window",
        ),
        (
            Params { sigma: 1.2, ..d() },
            Error::InvalidSigma(1.2),
            "sigma",
        ),
        (
            Params {
                knn: Knn::K(0),
                ..d()
            },
            Error::InvalidKnn(0),
            "knn",
        ),
    ];
    for (p, err, name) in cases {
        let e = p.check().unwrap_err();
        assert_eq!(e, err);
        assert!(e.to_string().starts_with(name), "{e}");
    }
    assert!(Params { s: f64::NAN, ..d() }.check().is_err());
    assert!(
        Params {
            s: 0.0,
            sigma: 0.0,
            decay: 1.0,
            gamma: 1.0,
            ..d()
        }
        .check()
        .is_ok()
    );
}

#[test]
fn knn_sizes_and_distance_names() {
    assert_eq!(Knn::All.k(20), None);
    assert_eq!(Knn::Half.k(20), Some(10));
    assert_eq!(Knn::Half.k(1), Some(1));
    assert_eq!(Knn::K(3).k(20), Some(3));
    assert_eq!("cosine".parse::<Distance>().unwrap(), Distance::Cosine);
    assert_eq!(Distance::Euclidean.to_string(), "euclidean");
    let e = "manhattan".parse::<Distance>().unwrap_err().to_string();
    assert!(e.contains("euclidean, cosine"), "{e}");
}

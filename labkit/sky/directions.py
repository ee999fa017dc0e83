"""Star directions at a time and site: J2000 equatorial and local east-north-up (ENU).

:func:`star_directions` uses astropy's ICRS -> AltAz transform (precession, nutation,
annual aberration, polar motion, UT1 and, optionally, atmospheric refraction), fully
offline: it never downloads IERS tables. It relies on the tables shipped in the
``astropy-iers-data`` package and reports (in ``StarDirections.notes`` and with a
:class:`ReducedAccuracyWarning`) when the time lies outside them.

:func:`enu_from_radec_simple` is the textbook formula (sidereal time, hour angle, no
precession, no refraction) the lab asks students to write; comparing the two shows the
size of what the simple formula leaves out.

Frames
------
- J2000 equatorial: x to the March equinox, z to the celestial north pole.
- ENU: x east, y north, z up (zenith) at the site; azimuth is measured from north
  through east, ``v = (cos h sin A, cos h cos A, sin h)``.
"""

from __future__ import annotations

import datetime as _dt
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points

__all__ = [
    "Site",
    "POKER_FLAT",
    "ReducedAccuracyWarning",
    "StarDirections",
    "star_directions",
    "j2000_from_radec",
    "enu_from_altaz",
    "altaz_from_enu",
    "gmst_deg_from_jd",
    "jd_from_datetime",
    "enu_from_radec_simple",
    "refraction_bennett_deg",
    "standard_pressure_hpa",
    "enu_from_ecef_rotation",
    "baseline_enu",
    "R_rect_enu_from_baseline",
]


class ReducedAccuracyWarning(UserWarning):
    """Star directions were computed with reduced accuracy (time outside the shipped tables)."""


@dataclass(frozen=True)
class Site:
    """An observing site on the WGS-84 ellipsoid.

    Parameters
    ----------
    lat_deg, lon_deg : float
        Geodetic latitude (north positive) and longitude (east positive), degrees.
    height_m : float
        Height above the ellipsoid, metres.
    name : str
        Label for plots.
    """

    lat_deg: float
    lon_deg: float
    height_m: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not -90.0 <= float(self.lat_deg) <= 90.0:
            raise ValueError(f"expected `lat_deg` in [-90, 90], got {self.lat_deg}")
        if not np.isfinite(float(self.lon_deg)) or not np.isfinite(float(self.height_m)):
            raise ValueError("`lon_deg` and `height_m` must be finite")

    def earth_location(self) -> Any:
        """Return the site as an ``astropy.coordinates.EarthLocation``."""
        import astropy.units as u
        from astropy.coordinates import EarthLocation

        return EarthLocation.from_geodetic(
            self.lon_deg * u.deg, self.lat_deg * u.deg, self.height_m * u.m
        )


#: Poker Flat Research Range, Alaska (approximate), where the seed paper's cameras stood.
POKER_FLAT = Site(65.126, -147.479, 500.0, "Poker Flat (approx.)")


@dataclass(frozen=True, repr=False)
class StarDirections:
    """Directions of catalogue stars seen from a site at a time.

    Attributes
    ----------
    enu : (N, 3) ndarray of float64
        Unit vectors in the local east-north-up frame (apparent, refracted if asked).
    j2000 : (N, 3) ndarray of float64
        Unit vectors in the J2000 equatorial frame (catalogue positions).
    alt_deg, az_deg : (N,) ndarray of float64
        Altitude and azimuth (from north through east), degrees.
    refraction : bool
        Whether atmospheric refraction was applied.
    pressure_hpa, temperature_c : float
        Atmosphere used for refraction.
    time_utc : str
        The observation time (ISO, UTC).
    notes : tuple of str
        Why accuracy is reduced, if it is (empty when the shipped tables cover the time).
    """

    enu: NDArray[np.float64]
    j2000: NDArray[np.float64]
    alt_deg: NDArray[np.float64]
    az_deg: NDArray[np.float64]
    refraction: bool
    pressure_hpa: float
    temperature_c: float
    time_utc: str
    notes: tuple[str, ...] = ()

    @property
    def reduced_accuracy(self) -> bool:
        """True when :attr:`notes` says something was approximated."""
        return bool(self.notes)

    @property
    def above_horizon(self) -> NDArray[np.bool_]:
        """(N,) mask of stars with positive apparent altitude."""
        return self.alt_deg > 0.0

    def __repr__(self) -> str:
        n_up = int(np.count_nonzero(self.above_horizon))
        acc = "reduced accuracy" if self.notes else "full accuracy"
        return (
            f"StarDirections({self.enu.shape[0]} stars, {n_up} above the horizon, "
            f"{self.time_utc}, refraction={self.refraction}, {acc})"
        )


# --------------------------------------------------------------------------------------
# small conversions


def j2000_from_radec(ra_deg: ArrayLike, dec_deg: ArrayLike) -> NDArray[np.float64]:
    """Return unit vectors from right ascension and declination (degrees).

    Returns
    -------
    (N, 3) ndarray of float64
        ``(cos d cos a, cos d sin a, sin d)``.

    Examples
    --------
    >>> j2000_from_radec([0.0, 90.0], [0.0, 0.0]).round(12) + 0.0
    array([[1., 0., 0.],
           [0., 1., 0.]])
    """
    a = np.radians(np.atleast_1d(as_float_array(ra_deg, "ra_deg")))
    d = np.radians(np.atleast_1d(as_float_array(dec_deg, "dec_deg")))
    if a.shape != d.shape or a.ndim != 1:
        raise ValueError(
            f"expected `ra_deg` and `dec_deg` of the same shape (N,), got {a.shape} and {d.shape}"
        )
    return np.column_stack([np.cos(d) * np.cos(a), np.cos(d) * np.sin(a), np.sin(d)])


def enu_from_altaz(alt_deg: ArrayLike, az_deg: ArrayLike) -> NDArray[np.float64]:
    """ENU unit vectors from altitude and azimuth (from north through east), degrees.

    Examples
    --------
    >>> enu_from_altaz([0.0, 90.0], [90.0, 0.0]).round(12) + 0.0
    array([[1., 0., 0.],
           [0., 0., 1.]])
    """
    h = np.radians(np.atleast_1d(as_float_array(alt_deg, "alt_deg")))
    A = np.radians(np.atleast_1d(as_float_array(az_deg, "az_deg")))
    return np.column_stack([np.cos(h) * np.sin(A), np.cos(h) * np.cos(A), np.sin(h)])


def altaz_from_enu(v_enu: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Altitude and azimuth (degrees, azimuth in [0, 360)) of ENU directions.

    Examples
    --------
    >>> alt, az = altaz_from_enu([[0.0, 1.0, 1.0]])
    >>> float(alt[0]), float(az[0])
    (45.0, 0.0)
    """
    v = check_points(v_enu, 3, name="v_enu")
    n = np.linalg.norm(v, axis=1)
    if np.any(n == 0):
        raise ValueError("`v_enu` contains a zero vector; directions must be non-zero")
    v = v / n[:, None]
    alt = np.degrees(np.arcsin(np.clip(v[:, 2], -1.0, 1.0)))
    az = np.degrees(np.arctan2(v[:, 0], v[:, 1])) % 360.0
    return alt, az


def _to_utc_datetime(time: Any) -> _dt.datetime:
    if isinstance(time, str):
        try:
            time = _dt.datetime.fromisoformat(time)
        except ValueError:
            raise ValueError(
                f"cannot parse the time {time!r}; use ISO 8601 with a zone, "
                f"e.g. '2012-02-01T10:00:00+00:00'"
            ) from None
    if isinstance(time, np.datetime64):
        raise ValueError(
            "numpy datetime64 has no time zone; pass "
            "datetime(..., tzinfo=datetime.timezone.utc) or an astropy Time"
        )
    if not isinstance(time, _dt.datetime):
        raise TypeError(
            f"expected `time` as a timezone-aware datetime or an astropy Time, "
            f"got {type(time).__name__}"
        )
    if time.tzinfo is None or time.utcoffset() is None:
        raise ValueError(
            f"`time` is a naive datetime ({time.isoformat()}): its time zone is ambiguous. "
            f"Attach one, e.g. `time.replace(tzinfo=datetime.timezone.utc)` if it is UTC, or "
            f"`zoneinfo.ZoneInfo('America/Anchorage')` for local time"
        )
    return time.astimezone(_dt.timezone.utc)


def jd_from_datetime(time: Any) -> float:
    """Julian date (UTC, used here as UT1) of a timezone-aware datetime.

    Examples
    --------
    >>> import datetime as dt
    >>> jd_from_datetime(dt.datetime(2000, 1, 1, 12, tzinfo=dt.timezone.utc))
    2451545.0
    """
    t = _to_utc_datetime(time)
    j2000 = _dt.datetime(2000, 1, 1, 12, tzinfo=_dt.timezone.utc)
    return 2451545.0 + (t - j2000).total_seconds() / 86400.0


def gmst_deg_from_jd(jd: ArrayLike) -> NDArray[np.float64] | float:
    """Greenwich mean sidereal time (degrees in [0, 360)) by the simple linear formula.

    Notes
    -----
    ``GMST = 280.46061837 + 360.98564736629 (JD - 2451545.0)`` degrees (Meeus,
    *Astronomical Algorithms*, eq. 12.4 without the tiny T^2 and T^3 terms; JD in UT1,
    here approximated by UTC, good to about a second of time).

    Examples
    --------
    >>> round(gmst_deg_from_jd(2451545.0), 8)
    280.46061837
    """
    j = as_float_array(jd, "jd")
    g = np.mod(280.46061837 + 360.98564736629 * (j - 2451545.0), 360.0)
    return float(g) if g.ndim == 0 else g


def enu_from_radec_simple(
    ra_deg: ArrayLike, dec_deg: ArrayLike, lat_deg: float, lon_deg: float, jd: float
) -> NDArray[np.float64]:
    """ENU directions from RA/Dec with the simple sidereal-time formula.

    No precession, nutation, aberration or refraction: the J2000 position is treated as
    the position of date. Good to a fraction of a degree for dates near 2000.

    Parameters
    ----------
    ra_deg, dec_deg : (N,) array_like
        Right ascension and declination, degrees.
    lat_deg, lon_deg : float
        Site latitude and longitude (east positive), degrees.
    jd : float
        Julian date (UT).

    Returns
    -------
    (N, 3) ndarray of float64
        Unit vectors (east, north, up).

    Notes
    -----
    Local sidereal time ``LST = GMST + lon``; hour angle ``H = LST - RA``; with latitude
    ``phi``::

        e = -cos d sin H
        n =  cos phi sin d - sin phi cos d cos H
        u =  sin phi sin d + cos phi cos d cos H

    Examples
    --------
    >>> # a star on the meridian at declination = latitude passes through the zenith
    >>> g = gmst_deg_from_jd(2451545.0)
    >>> enu_from_radec_simple([g + 10.0], [40.0], 40.0, 10.0, 2451545.0).round(9) + 0.0
    array([[0., 0., 1.]])
    """
    ra = np.radians(np.atleast_1d(as_float_array(ra_deg, "ra_deg")))
    dec = np.radians(np.atleast_1d(as_float_array(dec_deg, "dec_deg")))
    if ra.shape != dec.shape or ra.ndim != 1:
        raise ValueError(
            f"expected `ra_deg` and `dec_deg` of the same shape (N,), got {ra.shape} "
            f"and {dec.shape}"
        )
    phi = np.radians(float(lat_deg))
    lst = np.radians(gmst_deg_from_jd(float(jd)) + float(lon_deg))
    H = lst - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])


def standard_pressure_hpa(height_m: float) -> float:
    """Pressure of a standard atmosphere at ``height_m`` (isothermal, scale height 8.4 km).

    Examples
    --------
    >>> round(standard_pressure_hpa(0.0), 2)
    1013.25
    """
    return 1013.25 * float(np.exp(-float(height_m) / 8434.5))


def refraction_bennett_deg(
    alt_deg: ArrayLike, *, pressure_hpa: float = 1010.0, temperature_c: float = 10.0
) -> NDArray[np.float64]:
    """Atmospheric refraction (degrees) at a *true* altitude, Saemundsson's formula.

    Notes
    -----
    ``R = 1.02 / tan(h + 10.3 / (h + 5.11))`` arcminutes, times ``(P / 1010) (283 / (273 + T))``
    (Saemundsson 1986, in Meeus, *Astronomical Algorithms*, eq. 16.4). About 0.5 deg at the
    horizon, 1 arcmin at 45 deg. Apparent altitude = true altitude + R.

    Examples
    --------
    >>> round(float(refraction_bennett_deg(45.0)[0]) * 60, 2)   # arcminutes
    1.01
    """
    h = np.atleast_1d(as_float_array(alt_deg, "alt_deg"))
    r_arcmin = 1.02 / np.tan(np.radians(h + 10.3 / (h + 5.11)))
    scale = (float(pressure_hpa) / 1010.0) * (283.0 / (273.0 + float(temperature_c)))
    return np.where(h > -1.0, r_arcmin * scale / 60.0, 0.0)


# --------------------------------------------------------------------------------------
# sites and baselines


def _as_site(location: Any) -> Site:
    if isinstance(location, Site):
        return location
    try:
        from astropy.coordinates import EarthLocation
    except ImportError:  # pragma: no cover - astropy is a dependency
        EarthLocation = ()
    if EarthLocation and isinstance(location, EarthLocation):
        g = location.to_geodetic("WGS84")
        return Site(float(g.lat.deg), float(g.lon.deg), float(g.height.to_value("m")))
    if isinstance(location, dict):
        return Site(
            float(location["lat_deg"]),
            float(location["lon_deg"]),
            float(location.get("height_m", 0.0)),
        )
    if isinstance(location, (tuple, list, np.ndarray)) and len(location) in (2, 3):
        vals = [float(v) for v in location]
        return Site(vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)
    raise TypeError(
        "expected `location` as labkit.sky.Site, (lat_deg, lon_deg[, height_m]) "
        f"or astropy EarthLocation, got {type(location).__name__}"
    )


def enu_from_ecef_rotation(lat_deg: float, lon_deg: float) -> NDArray[np.float64]:
    """Rotation ``R_enu_ecef`` at a geodetic latitude and longitude.

    Examples
    --------
    >>> enu_from_ecef_rotation(0.0, 0.0).round(12) + 0.0
    array([[0., 1., 0.],
           [0., 0., 1.],
           [1., 0., 0.]])
    """
    phi, lam = np.radians(float(lat_deg)), np.radians(float(lon_deg))
    sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
    return np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])


def baseline_enu(site_a: Any, site_b: Any) -> NDArray[np.float64]:
    """Vector from site A to site B in A's ENU frame, metres (WGS-84).

    Examples
    --------
    >>> b = baseline_enu(Site(65.0, -147.0), Site(65.0, -147.0 + 0.0635))
    >>> round(float(b[0]) / 1000, 1)
    3.0
    """
    a, b = _as_site(site_a), _as_site(site_b)
    pa = np.array([v.to_value("m") for v in a.earth_location().geocentric])
    pb = np.array([v.to_value("m") for v in b.earth_location().geocentric])
    return enu_from_ecef_rotation(a.lat_deg, a.lon_deg) @ (pb - pa)


def R_rect_enu_from_baseline(baseline: ArrayLike) -> NDArray[np.float64]:
    """Rotation from ENU to the paper's *rectified* frame of a camera pair.

    X points along the baseline (camera A to camera B), Y is horizontal and perpendicular
    to X, and Z = X x Y points upward (away from the Earth).

    Examples
    --------
    >>> R_rect_enu_from_baseline([0.0, 3000.0, 0.0]).round(12) + 0.0
    array([[ 0.,  1.,  0.],
           [-1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    from labkit.errors import DegenerateConfigurationError

    x = as_float_array(baseline, "baseline").reshape(-1)
    if x.shape != (3,):
        raise ValueError(f"expected `baseline` with shape (3,), got {x.shape}")
    if np.linalg.norm(x[:2]) < 1e-9 * max(float(np.linalg.norm(x)), 1e-300):
        raise DegenerateConfigurationError(
            "the baseline is vertical: the rectified frame's horizontal Y axis is undefined; "
            "use two stations separated horizontally"
        )
    X = x / np.linalg.norm(x)
    Y = np.cross([0.0, 0.0, 1.0], X)
    Y /= np.linalg.norm(Y)
    Z = np.cross(X, Y)
    return np.vstack([X, Y, Z])


# --------------------------------------------------------------------------------------
# astropy, offline


_TABLE_RANGE: tuple[float, float] | None = None


@contextmanager
def _offline_iers() -> Iterator[None]:
    """Never download: use the IERS tables shipped with astropy-iers-data, whatever their age."""
    from astropy.utils import iers

    with (
        iers.conf.set_temp("auto_download", False),
        iers.conf.set_temp("auto_max_age", None),
        iers.conf.set_temp("iers_degraded_accuracy", "warn"),
    ):
        yield


def _iers_mjd_range() -> tuple[float, float]:
    global _TABLE_RANGE
    if _TABLE_RANGE is None:
        from astropy.utils import iers

        with _offline_iers():
            tab = iers.earth_orientation_table.get()
            mjd = np.asarray(tab["MJD"].value if hasattr(tab["MJD"], "value") else tab["MJD"])
        _TABLE_RANGE = (float(mjd[0]), float(mjd[-1]))
    return _TABLE_RANGE


def _as_astropy_time(time: Any) -> Any:
    from astropy.time import Time

    if isinstance(time, Time):
        if time.ndim != 0:
            raise ValueError(f"expected a single time, got an astropy Time of shape {time.shape}")
        return time
    t = _to_utc_datetime(time)
    return Time(t.replace(tzinfo=None), scale="utc")


def _summarise_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    notes = []
    texts = {str(w.message) for w in caught}
    if any("dubious year" in s for s in texts):
        notes.append(
            "the time is beyond the shipped leap-second table (ERFA 'dubious year'): "
            "UTC may be off by a leap second (up to 15 arcsec in hour angle)"
        )
    if any("polar motion" in s for s in texts):
        notes.append("polar motion taken from the 50-year mean (arcsecond level)")
    if any("outside" in s and "1900-2100" in s for s in texts):
        notes.append("the Earth ephemeris is used outside 1900-2100 (reduced accuracy)")
    known = ("dubious year", "polar motion", "1900-2100")
    for s in sorted(texts):
        if not any(k in s for k in known):
            notes.append(s.splitlines()[0][:200])
    return notes


def star_directions(
    stars: Any,
    time: Any,
    location: Any,
    *,
    refraction: bool = True,
    pressure_hpa: float | None = None,
    temperature_c: float = 0.0,
    relative_humidity: float = 0.0,
    wavelength_um: float = 0.55,
    warn: bool = True,
) -> StarDirections:
    """Apparent directions of catalogue stars from a site at a time, with astropy.

    Parameters
    ----------
    stars : StarCatalog or (N, 2) array_like
        The stars, or their J2000 ``(ra_deg, dec_deg)`` rows.
    time : datetime.datetime (timezone-aware) or astropy.time.Time
        The observation time. Naive datetimes raise `ValueError`.
    location : Site, (lat_deg, lon_deg[, height_m]) or astropy EarthLocation
        The observer.
    refraction : bool, optional
        Apply atmospheric refraction (astropy's model, for ``wavelength_um``).
    pressure_hpa : float, optional
        Station pressure; default a standard atmosphere at the site's height.
    temperature_c, relative_humidity, wavelength_um : float, optional
        Atmosphere and wavelength for the refraction model.
    warn : bool, optional
        Emit a :class:`ReducedAccuracyWarning` when accuracy is reduced (the reasons are
        always in ``notes``).

    Returns
    -------
    StarDirections
        ``enu`` and ``j2000`` unit vectors, altitude, azimuth, and accuracy notes.

    Notes
    -----
    ICRS -> AltAz (IAU 2006/2000A precession-nutation, annual aberration, Earth rotation
    from UT1, polar motion; refraction via ERFA's ``refco``), then
    ``v_enu = (cos h sin A, cos h cos A, sin h)``. IERS tables come from the
    ``astropy-iers-data`` package; nothing is downloaded. Outside those tables UT1-UTC
    and polar motion are extrapolated and ``notes`` says so.

    Refraction uses ERFA's two-coefficient model, accurate above about 5 deg altitude
    and held constant below about 4 deg (the real refraction at the horizon, about 34
    arcmin, depends on the weather): do not calibrate on stars near the horizon.

    Examples
    --------
    >>> import datetime as dt
    >>> t = dt.datetime(2012, 2, 1, 10, 0, tzinfo=dt.timezone.utc)
    >>> d = star_directions([[279.2347, 38.7837]], t, POKER_FLAT)   # Vega
    >>> d.enu.shape, bool(abs(np.linalg.norm(d.enu[0]) - 1) < 1e-12), d.notes
    ((1, 3), True, ())
    """
    import astropy.units as u
    from astropy.coordinates import AltAz, SkyCoord

    from labkit.sky.catalog import StarCatalog

    if isinstance(stars, StarCatalog):
        ra, dec = stars.ra_deg.copy(), stars.dec_deg.copy()
    else:
        rd = check_points(stars, 2, name="stars")
        ra, dec = rd[:, 0], rd[:, 1]
    site = _as_site(location)
    if pressure_hpa is None:
        pressure_hpa = standard_pressure_hpa(site.height_m)
    p = float(pressure_hpa)
    if not np.isfinite(p) or p < 0:
        raise ValueError(f"expected `pressure_hpa` >= 0, got {pressure_hpa}")

    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with _offline_iers():
            t = _as_astropy_time(time)
            lo, hi = _iers_mjd_range()
            mjd = float(t.utc.mjd)
            if mjd > hi or mjd < lo:
                notes.append(
                    f"the time (MJD {mjd:.1f}) is outside the shipped IERS table "
                    f"(MJD {lo:.0f}..{hi:.0f}): UT1-UTC is extrapolated, expect errors "
                    f"growing by roughly 15 arcsec per second of UT1 drift; update "
                    f"the astropy-iers-data package"
                )
            frame = AltAz(
                obstime=t,
                location=site.earth_location(),
                pressure=(p if refraction else 0.0) * u.hPa,
                temperature=float(temperature_c) * u.deg_C,
                relative_humidity=float(relative_humidity),
                obswl=float(wavelength_um) * u.micron,
            )
            aa = SkyCoord(ra=ra * u.deg, dec=dec * u.deg, frame="icrs").transform_to(frame)
            alt = np.asarray(aa.alt.deg, dtype=np.float64).reshape(-1)
            az = np.asarray(aa.az.deg, dtype=np.float64).reshape(-1)
            t_iso = t.utc.isot
    notes.extend(_summarise_warnings(list(caught)))
    if notes and warn:
        warnings.warn(
            "star directions have reduced accuracy: " + "; ".join(notes),
            ReducedAccuracyWarning,
            stacklevel=2,
        )
    return StarDirections(
        enu=enu_from_altaz(alt, az),
        j2000=j2000_from_radec(ra, dec),
        alt_deg=alt,
        az_deg=az,
        refraction=bool(refraction),
        pressure_hpa=p if refraction else 0.0,
        temperature_c=float(temperature_c),
        time_utc=t_iso,
        notes=tuple(notes),
    )
